"""The real device over CAN (no ROS import): frame map, codec, device models, the CanBackend,
and the simulated firmware that speaks the same frames.

- :mod:`.frame_map` — ``config/can_map.yaml``, validated on load (bus load, COB-IDs, widths);
- :mod:`.codec` — pack/unpack one frame (actual data length checked, never the dlc);
- :mod:`.encoders`, :mod:`.ati`, :mod:`.brake_board`, :mod:`.faulhaber` — host-side devices;
- :mod:`.backend` — :class:`~bam_driver.can.backend.CanBackend` (DriverCore ``Backend``);
  :mod:`.buses` — opening the map's buses;
- :mod:`.startup` — start-up configuration (drive by SDO, :mod:`.sdo`; ATI calibration read),
  its settings validated in :mod:`.startup_config`;
- :mod:`.faults` — fault codes and latch; :mod:`.firmware` — simulated firmware, ``sim_firmware``
  (its start-up side: :mod:`.sim_startup`).

docs/REAL_DEVICE.md explains bring-up on the lab PC.
"""
