"""The simulated device firmware (no ROS import): the device side of every CAN frame of
``config/can_map.yaml``, with the simulated BAM behind it.

- :mod:`.device` — :class:`~bam_sim.firmware.device.SimulatedFirmware`: brake board, Faulhaber
  drive (CiA 301/402), encoder board and ATI Mini45, wall- or SYNC-clocked, fault injection;
- :mod:`.configuration` — the device's configuration side: the drive's object dictionary behind
  its SDO server and the ATI's calibration answers (what the host's start-up reads and writes);
- :mod:`.control` — the JSON-lines control channel (status, injections from another process);
- :mod:`.cli` — ``sim_firmware``: the firmware in its own process on 127.0.0.1;
- :mod:`.socketcand_server` — a socketcand-protocol server (a lighter loopback transport than
  python-can-remote); :mod:`.loopback` — relaxed-timing map and free ports for a dev VM.
"""
