"""``driver -p backend:=can`` against ``sim_firmware`` in its own process (python-can-remote on
127.0.0.1), with the controller and the viscous VE: the graph runs over CAN frames; killing the
driver lets the firmware's brake board and drive watchdogs take the device to 0; a fault
injected in the firmware (its control channel on 127.0.0.1) is latched by the driver, which
sends the safe command every cycle until ``~/reset``.

Assertions are on counts and states (cycles, frames, fault codes), never on wall-clock timing:
the VM stalls. The real-time tests use :func:`bam_sim.firmware.loopback.write_loopback_map`'s copy
of ``config/can_map.yaml`` on both sides (age, heartbeat and watchdog limits ≥ 1000 cycles,
host-stall fault off): with the lab-PC limits a 65-170 ms stall of one process latches a fault
within seconds. The fault-latch test runs in lockstep against the SYNC-clocked firmware with the
lab map itself (nothing is late in lockstep). The
exact lab-map watchdog counts are checked in-process (test/can/test_faults.py) and across
processes without ROS (test/can/test_cross_process.py).
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import pytest
from node_helpers import CONTROLLER_ARGS, DRIVER_ARGS, VE_ARGS, Diagnostics
from ros_helpers import wait_for
from sensor_msgs.msg import JointState

from bam_driver.can.frame_map import load_can_map
from bam_msgs_py.names import Topics
from bam_msgs_py.qos import SENSOR_QOS
from bam_sim.firmware.control import control_request, parse_events
from bam_sim.firmware.loopback import free_loopback_ports, write_loopback_map

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.long]

STATE, CAN = "bam_driver: state", "bam_driver: can"
CAN_MAP_LAB = Path(__file__).resolve().parents[2] / "config" / "can_map.yaml"


class Device:
    """sim_firmware (channels on PORT, PORT+1, control channel on PORT+2) and its driver.

    ``lockstep``: the firmware SYNC-clocked with the lab map, the driver in lockstep; else the
    firmware on the wall clock with the relaxed loopback map, the driver in real time."""

    def __init__(self, launch, *, operator: bool = True, lockstep: bool = False) -> None:
        self.port = free_loopback_ports(3)
        self.control_port = self.port + 2
        self.lockstep = lockstep
        self.can_map = (
            CAN_MAP_LAB
            if lockstep
            else write_loopback_map(launch.log_dir / "can_map_loopback.yaml")
        )
        argv = [
            "sim_firmware",
            "--port",
            str(self.port),
            "--control-port",
            str(self.control_port),
            "--host",
            "127.0.0.1",
            "--can-map",
            str(self.can_map),
            *(["--sync-clocked"] if lockstep else []),
        ]
        self.fw = launch([*argv, *([] if operator else ["--no-operator"])], name="sim_firmware")
        self.fw.wait_for_output(r'"event": "ready"', timeout=30)
        self.launch = launch

    def driver_args(self) -> list[str]:
        return [
            *DRIVER_ARGS,
            "-p",
            "backend:=can",
            "-p",
            f"can_map:={self.can_map}",
            "-p",
            "can_interface:=remote",
            "-p",
            f"can_channel_main:=ws://127.0.0.1:{self.port}/",
            "-p",
            f"can_channel_ft:=ws://127.0.0.1:{self.port + 1}/",
            "-p",
            f"lockstep:={'true' if self.lockstep else 'false'}",
        ]

    def start_driver(self):
        self.driver = self.launch(["driver", *self.driver_args()], name="driver")
        return self.driver

    def status(self) -> dict:
        ans = control_request(self.control_port, {"op": "status"})
        assert ans["ok"], ans
        return ans

    def inject(self, op: str, *args) -> dict:
        ans = control_request(self.control_port, {"op": op, "args": list(args)})
        assert ans["ok"], ans
        return ans


def _graph(launch, ros_context, operator: bool = True, lockstep: bool = False):
    dev = Device(launch, operator=operator, lockstep=lockstep)
    diag = Diagnostics(ros_context)
    sim_time = ["-p", "use_sim_time:=true"] if lockstep else []
    launch(["controller", *CONTROLLER_ARGS, *sim_time])
    launch(["viscous", *VE_ARGS, *sim_time])
    dev.start_driver()
    return dev, diag


def _commanding(dev: Device, diag: Diagnostics, commands: int = 1000) -> dict:
    """Wait until the driver is commanding the device over CAN without a fault."""
    d = diag.wait(
        STATE, lambda v: int(v["commands"]) > commands and v["watchdog"] == "commanding", timeout=60
    )
    wait_for(
        lambda: dev.status()["drive_state"] == "operation_enabled",
        30,
        what="drive enabled by the driver's controlword",
    )
    return d


def test_can_backend_drives_the_graph(launch, ros_context):
    joints = ros_context.subscribe(JointState, Topics.JOINT_STATES, SENSOR_QOS)
    dev, diag = _graph(launch, ros_context)
    d = _commanding(dev, diag)
    joints.wait_for_count(500)
    c = diag.wait(CAN, lambda v: int(v["cycle"]) > 2000, timeout=30)
    assert c["faults"] == "0" and c["_level"] == 0, c
    assert int(c["rx_frames"]) > 2000 and int(c["tx_frames"]) > 2000
    assert c["drive_state"] == "operation_enabled"
    assert d["backend"] == "can" and d["fault"] == "" and d["lockstep"] in ("false", "False")
    ctl = diag.wait("bam_controller: state", lambda v: int(v["steps"]) > 500)
    assert ctl["ve_publishers"] == "1"
    # the simulated operator moves the grip behind the firmware: positions over CAN change
    msgs = joints.wait_for_count(3000, timeout=60)
    spread = [max(m.position[j] for m in msgs) - min(m.position[j] for m in msgs) for j in range(3)]
    assert max(spread) > 1e-4, spread
    st = dev.status()
    assert st["last_brake_cmd_cycle"] is not None and not st["brake_tripped"]
    # the drive starts unconfigured (like after power-up): the driver's SDO start-up set CST
    assert st["modes_of_operation"] == 10
    assert dev.fw.alive


def test_kill_driver_device_reaches_zero(launch, ros_context):
    dev, diag = _graph(launch, ros_context)
    cmap = load_can_map(dev.can_map)
    wd = int(cmap.devices["brake_board"]["watchdog_cycles"])
    hb_timeout = int(cmap.devices["motor"]["heartbeat_timeout_cycles"])
    _commanding(dev, diag)
    mark = len(dev.fw.output())
    dev.driver.popen.send_signal(signal.SIGKILL)  # no safe command on the way out
    dev.driver.popen.wait(10)

    def kinds() -> set[str]:
        return {e["event"] for e in parse_events(dev.fw.output()[mark:])}

    wait_for(
        lambda: {"brake_watchdog", "heartbeat_consumer_timeout"} <= kinds(),
        30,
        what="firmware watchdog events after the kill",
    )
    evs = parse_events(dev.fw.output()[mark:])
    brake = [e for e in evs if e["event"] == "brake_watchdog"][-1]
    assert brake["cycle"] - brake["last_command_cycle"] <= wd + 1
    hb = [e for e in evs if e["event"] == "heartbeat_consumer_timeout"][-1]
    assert hb["cycle"] - hb["last_host_heartbeat_cycle"] <= hb_timeout + 1
    assert any(e["event"] == "drive_fault" and e["emcy"] == "0x8130" for e in evs)
    st = dev.status()
    assert st["brake_setpoints_a"] == [0.0, 0.0, 0.0] and st["brake_tripped"]
    assert st["drive_state"] == "fault"
    assert st["target_torque_nm"] == 0.0
    # The actual torque follows the drive's current loop (first-order, 0.3 ms) down from whatever
    # the last command was: read a few cycles after the fault it can still be 1e-6 N·m.
    wait_for(
        lambda: abs(dev.status()["motor_torque_nm"]) <= 1e-9,
        10,
        what=lambda: f"motor torque decaying to 0 after the fault: {dev.status()}",
    )


def test_injected_fault_latched_until_reset(launch, ros_context):
    """In lockstep against the SYNC-clocked firmware (lab map, exact frame ages): the outcome
    depends on the frames only, not on how the two cores are shared."""
    from std_srvs.srv import Trigger

    dev, diag = _graph(launch, ros_context, lockstep=True)
    d = _commanding(dev, diag)
    assert d["lockstep"].lower() == "true"
    assert diag.wait(CAN, lambda v: int(v["cycle"]) > 1000)["faults"] == "0"
    dev.inject("emcy", 0x2310)
    c = diag.wait(CAN, lambda v: "emcy" in v["fault_codes"].split(","), timeout=30)
    assert c["_level"] == 2 and "0x2310" in c["_message"] + c.get("fault_0", "")
    first = diag.wait(STATE, lambda v: v["fault"] != "")
    assert first["_level"] == 2 and first["safe"].lower() == "true"
    # the lifecycle's error path: unconfigured, the backend kept open for the safe frames
    held = diag.wait(STATE, lambda v: v["lifecycle"] == "unconfigured", timeout=30)
    assert held["_level"] == 2 and held["fault"] != "" and "configure" in held["_message"], held
    # latched: many cycles later the fault is still there and the device still gets the safe
    # command (safe brake currents 0 A; controlword 0x07: the drive is not re-enabled)
    cycles0 = int(c["cycle"])
    later = diag.wait(CAN, lambda v: int(v["cycle"]) > cycles0 + 2000, timeout=60)
    assert "emcy" in later["fault_codes"].split(",")
    for _ in range(5):  # let time pass: five looks, 50 ms apart
        st = dev.status()
        assert st["brake_setpoints_a"] == [0.0, 0.0, 0.0], st
        assert st["target_torque_nm"] == 0.0 and st["drive_state"] != "operation_enabled", st
        time.sleep(0.05)
    s2 = diag.wait(STATE, lambda v: int(v["cycles"]) > int(first["cycles"]) + 1000)
    assert s2["fault"] != "" and s2["safe"].lower() == "true"
    # ~/reset: the drive gets a fault reset; a second request may be needed while its
    # statusword still says fault for a cycle or two
    answers = []

    def reset_done() -> bool:
        answers.append(ros_context.call(Trigger, "/bam_driver/reset", Trigger.Request()))
        return answers[-1].success

    wait_for(reset_done, interval=0.2, what=lambda: f"a successful reset: {answers[-3:]}")
    clear = diag.wait(CAN, lambda v: v["faults"] == "0" and int(v["cycle"]) > int(later["cycle"]))
    assert clear["_level"] == 0
    assert clear["sync_timeouts"] == "0"
    wait_for(
        lambda: dev.status()["drive_state"] == "operation_enabled",
        30,
        what="drive re-enabled after the reset",
    )
    diag.wait(
        STATE,
        lambda v: v["fault"] == "" and v["watchdog"] == "commanding" and v["lifecycle"] == "active",
    )


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-v"]))
