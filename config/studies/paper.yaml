# The paper's §4 as a study on the live graph (`bam study config/studies/paper.yaml`): the trials
# of `bam reproduce`, each taken from config/sim.yaml's protocol section (its VE, the dot, the
# duration and settle interval), so both run the same plant, operator and controller.
# Table I (friction, control off) and Table II (friction, control on: compensation only), then
# the viscous field (Fig. 4) and the Coulomb field (Fig. 5) on pitch and on the linear axis,
# control off and on (Table IV). `bam study` writes DIR/metrics.json with reproduce's keys.
study:
  name: paper
  repetitions: 1
  order: as_written
  pause_s: 2.0                # s of free motion between trials (the VE swap happens in it)
graph:
  backend: sim
  lockstep: true
  layout: composed
conditions:
  - {protocol: friction, axis: linear, control: "off"}
  - {protocol: friction, axis: linear, control: "on"}
  - {protocol: viscous, axis: pitch, control: "off"}
  - {protocol: viscous, axis: pitch, control: "on"}
  - {protocol: viscous, axis: linear, control: "off"}
  - {protocol: viscous, axis: linear, control: "on"}
  - {protocol: coulomb, axis: pitch, control: "off"}
  - {protocol: coulomb, axis: pitch, control: "on"}
  - {protocol: coulomb, axis: linear, control: "off"}
  - {protocol: coulomb, axis: linear, control: "on"}
