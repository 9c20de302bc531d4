# CAN frame map of the real BAM (bam_driver.can.frame_map.load_can_map validates it on load).
# Plain YAML. Directions: tx = host -> device, rx = device -> host. Physical value = raw * scale + offset.
# Types: u8 i8 u16 i16 u32 i32 f32. period_cycles: frames per control cycle = 1 / period_cycles
# (0 = event-driven, e.g. EMCY: not in the bus-load estimate). max_age_cycles: an rx frame older than
# this is a stale-data fault (0 = no age check). "confirm" = must come from a datasheet/certificate
# (docs/REAL_DEVICE.md says which and where).
rate_hz: 1000.0              # Hz; control cycle (= driver.yaml rate_hz)
max_bus_load: 0.60           # fraction; estimated worst-case load per channel must stay below (loader refuses)
canopen_node_ids: [1, 127]   # CANopen nodes in use: 1 = Faulhaber motion controller (confirm), 127 = the host (heartbeat producer)

channels:                    # python-can Bus(**kwargs) per channel; the lab PC: interface socketcan, channel can0 / can1
  main: {interface: virtual, channel: bam_main, bitrate: 1000000}   # motor, brake board, encoders
  ft: {interface: virtual, channel: bam_ft, bitrate: 1000000}       # ATI Mini45 alone (~30 % of a 1 Mbit/s bus)

faults:                           # bam_driver.can.faults.CanFaultLimits (fault thresholds of the CAN backend)
  stall_cycles: 5                 # host loop: more than this many periods between two cycles -> LOOP_STALL fault
  unknown_ids_per_window: 10      # unknown-id frames tolerated per window (counted + rate-limited log); more -> fault
  unknown_window_cycles: 1000     # cycles; window of the unknown-id and bus-error counts
  bus_errors_per_window: 10       # error frames tolerated per window; more -> BUS_ERROR fault (bus-off faults at once)
  max_rx_frames_per_cycle: 64     # more frames in one cycle than this -> BABBLE fault
  log_every: 1000                 # rate limit: log the 1st unknown id and then every log_every-th
  send_timeout_s: 0.001           # s; python-can send timeout (None would block on a full virtual queue)

devices:
  encoders:                       # packed encoder board frame (CiA 406 encoders behind it; confirm models)
    counts_per_unit: [10430.378350470453, 10430.378350470453, 200000.0]  # counts/rad (65536/2pi), counts/rad, counts/m (5 um): confirm
    home_position: [0.0, 0.0, 0.76]  # rad, rad, m; first sample is unwrapped to the 16-bit branch nearest this (start within half a wrap)
    position_range: [[-1.65, 1.65], [-0.78, 0.78], [0.20, 1.30]]  # rad, rad, m; outside -> OUT_OF_RANGE (workspace + margin)
    max_step_counts: 2000         # counts per cycle; larger |delta| (yaw 0.19 rad/ms, linear 10 m/s) -> OUT_OF_RANGE (jump)
  brake_board:
    # (the torque -> coil current table is the driver's: config/driver.yaml brake_lut, used by every backend)
    watchdog_cycles: 20           # board cycles without a brake_cmd -> all coils 0 A (the board's own watchdog)
  ati:
    base_id: 0x3E                 # Net CAN OEM base id (default 0x20 collides with RPDOs of nodes 1-15): confirm / set with opcode 0xD
    calibration_source: sensor    # sensor: READ_MATRIX (0x2) / READ_COUNTSPERU (0x7) at start-up, the values below (if given) are a cross-check; config: the values below
    calibration_tolerance: 1.0e-4  # relative; sensor vs map entry beyond this (of the row's largest |entry|, or of the count) -> start-up error
    read_timeout_s: 0.5           # s; longest wait for the answer to one start-up request (READ_MATRIX row, READ_COUNTSPERU, serial, firmware)
    counts_per_force: 16.0        # counts/N (READ_COUNTSPERU, SI-290-10 certificate: confirm)
    counts_per_torque: 500.0      # counts/(N*m) (READ_COUNTSPERU: confirm)
    saturation_counts: 32000      # |gauge| >= this -> F/T saturation fault (gauges are i16, ATI: near +-32767)
    calibration_matrix:           # 6x6, wrench counts = C . gauges (READ_MATRIX rows; SI-290-10 certificate: confirm). Placeholder.
      - [0.5, 0.0, 0.0, 0.0, 0.0, 0.0]
      - [0.0, 0.5, 0.0, 0.0, 0.0, 0.0]
      - [0.0, 0.0, 0.5, 0.0, 0.0, 0.0]
      - [0.0, 0.0, 0.0, 0.5, 0.0, 0.0]
      - [0.0, 0.0, 0.0, 0.0, 0.5, 0.0]
      - [0.0, 0.0, 0.0, 0.0, 0.0, 0.5]
  motor:
    node_id: 1                    # CANopen node id of the motion controller (confirm)
    host_node_id: 127             # our heartbeat producer id (0x700 + 127)
    torque_constant_nm_per_a: 0.0401  # kt of the 3257 (confirm), for the reported motor current
    heartbeat_period_cycles: 10   # host heartbeat period (the drive's consumer 0x1016 watches it)
    heartbeat_timeout_cycles: 30  # drive heartbeat missing this long -> HEARTBEAT_LOST; also the drive's consumer time
    sdo_timeout_s: 0.5            # s; longest wait for one SDO response at start-up (canopen's client uses 0.3 s)
    rated_torque_use: check       # 0x6076 read at start-up: check = must equal the torque scale below (scale = 0x6076 mN*m / 1e6), scale = use it as the scale
    rated_torque_tolerance: 0.001  # relative; check: |0x6076 / 1e6 - scale| beyond this -> start-up error
    # CiA 301 expedited SDO at start-up, in order, after NMT "enter pre-operational" (before the first cycle).
    # access: read (logged), write, check (read, must equal value: `why` says what a mismatch means).
    # value: an integer, or cycle_period_us (1e6 / rate_hz), consumer_heartbeat ((host_node_id << 16) |
    # heartbeat_timeout_cycles in ms), producer_heartbeat_ms (motor_heartbeat period in ms). use: rated_torque.
    # An SDO abort or timeout is a start-up error: no motor output (docs/REAL_DEVICE.md).
    startup_sdo:
      - {name: device_type, index: 0x1000, type: u32, access: read}
      - {name: vendor_id, index: 0x1018, subindex: 1, type: u32, access: read}
      - {name: product_code, index: 0x1018, subindex: 2, type: u32, access: read}
      - {name: revision, index: 0x1018, subindex: 3, type: u32, access: read}
      - {name: serial_number, index: 0x1018, subindex: 4, type: u32, access: read}
      - {name: modes_of_operation, index: 0x6060, type: i8, access: write, value: 10}   # 10 = cyclic synchronous torque
      - {name: modes_of_operation_display, index: 0x6061, type: i8, access: check, value: 10,
         why: "the drive does not run cyclic synchronous torque (mode 10)"}
      - {name: communication_cycle_period, index: 0x1006, type: u32, access: write, value: cycle_period_us}
      - {name: consumer_heartbeat_time, index: 0x1016, subindex: 1, type: u32, access: write, value: consumer_heartbeat}
      - {name: producer_heartbeat_time, index: 0x1017, type: u16, access: write, value: producer_heartbeat_ms}
      - {name: abort_connection_option, index: 0x6007, type: i16, access: write, value: 1}  # 1 = fault on heartbeat loss (confirm: 2 disable voltage, 3 quick stop)
      - {name: rated_torque, index: 0x6076, type: u32, access: read, use: rated_torque}   # mN*m (confirm unit)
    # CiA 402: controlword 0x6040, statusword 0x6041, mode 0x6060 = 10 (CST), target torque 0x6071 and
    # torque actual 0x6077 in per-mille of rated torque 0x6076 (the scale of those fields below)

frames:
  - {name: sync, id: 0x080, channel: main, direction: tx, length: 0, period_cycles: 1, canopen: true, fields: []}
  - name: motor_rpdo1             # RPDO1 of node 1 (0x200 + 1), transmission type 1 (acts on the next SYNC)
    id: 0x201
    channel: main
    direction: tx
    length: 4
    byte_order: little            # CANopen is little-endian
    period_cycles: 1
    canopen: true
    fields:
      - {name: controlword, type: u16, range: [0, 65535], safe: 7, od: 0x6040}      # 0x07 switch on (no torque)
      - {name: target_torque, type: i16, scale: 7.0e-5, unit: N*m, range: [-0.13, 0.13], safe: 0.0, od: 0x6071}  # per-mille of 0x6076 = 70 mN*m (confirm)
  - name: motor_tpdo1             # TPDO1 of node 1 (0x180 + 1), sent after each SYNC
    id: 0x181
    channel: main
    direction: rx
    length: 4
    byte_order: little
    period_cycles: 1
    max_age_cycles: 5
    canopen: true
    fields:
      - {name: statusword, type: u16, range: [0, 65535], od: 0x6041}
      - {name: torque_actual, type: i16, scale: 7.0e-5, unit: N*m, range: [-0.2, 0.2], od: 0x6077}
  - {name: motor_emcy, id: 0x081, channel: main, direction: rx, length: 8, period_cycles: 0, canopen: true,
     fields: [{name: error_code, type: u16}, {name: error_register, type: u8}, {name: vendor0, type: u8},
              {name: vendor1, type: u32}]}
  - {name: motor_heartbeat, id: 0x701, channel: main, direction: rx, length: 1, period_cycles: 10, max_age_cycles: 30,
     canopen: true, fields: [{name: nmt_state, type: u8}]}
  - {name: host_heartbeat, id: 0x77F, channel: main, direction: tx, length: 1, period_cycles: 10, canopen: true,
     fields: [{name: nmt_state, type: u8, range: [5, 5], safe: 5}]}
  - {name: nmt, id: 0x000, channel: main, direction: tx, length: 2, period_cycles: 0, canopen: true,
     fields: [{name: command, type: u8}, {name: node, type: u8}]}
  - name: brake_cmd               # brake board setpoints (custom frame)
    id: 0x110
    channel: main
    direction: tx
    length: 7
    byte_order: little
    period_cycles: 1
    fields:
      - {name: current_yaw, type: u16, scale: 1.0e-4, unit: A, range: [0.0, 0.5], safe: 0.0}
      - {name: current_pitch, type: u16, scale: 1.0e-4, unit: A, range: [0.0, 0.5], safe: 0.0}
      - {name: current_linear, type: u16, scale: 1.0e-4, unit: A, range: [0.0, 0.5], safe: 0.0}
      - {name: seq, type: u8, role: sequence}
  - name: brake_status            # brake board measured coil currents, every 2nd cycle (bus budget)
    id: 0x111
    channel: main
    direction: rx
    length: 8
    byte_order: little
    period_cycles: 2
    max_age_cycles: 6
    fields:
      - {name: current_yaw, type: u16, scale: 1.0e-4, unit: A, range: [0.0, 0.6]}
      - {name: current_pitch, type: u16, scale: 1.0e-4, unit: A, range: [0.0, 0.6]}
      - {name: current_linear, type: u16, scale: 1.0e-4, unit: A, range: [0.0, 0.6]}
      - {name: seq, type: u8, role: sequence}
      - {name: status, type: u8, range: [0, 1], role: status}   # bit0 watchdog tripped (info); other bits = board fault
  - name: encoders                # encoder board: 16-bit wrapped counts
    id: 0x120
    channel: main
    direction: rx
    length: 7
    byte_order: little
    period_cycles: 1
    max_age_cycles: 3
    fields:
      - {name: yaw, type: u16, unit: count}
      - {name: pitch, type: u16, unit: count}
      - {name: linear, type: u16, unit: count}
      - {name: seq, type: u8, role: sequence}
  - {name: ati_poll, id: 0x3E0, channel: ft, direction: tx, length: 0, period_cycles: 1, fields: []}  # (base << 4) | 0x0
  - name: ati_reply0              # same id as the poll, other direction and length
    id: 0x3E0
    channel: ft
    direction: rx
    length: 8
    byte_order: big               # ATI Net CAN: big-endian
    period_cycles: 1
    max_age_cycles: 3
    fields:
      - {name: status, type: u16, range: [0, 0], role: status}
      - {name: sg0, type: i16, unit: count}
      - {name: sg2, type: i16, unit: count}
      - {name: sg4, type: i16, unit: count}
  - name: ati_reply1              # (base << 4) | 0x1
    id: 0x3E1
    channel: ft
    direction: rx
    length: 6
    byte_order: big
    period_cycles: 1
    max_age_cycles: 3
    fields:
      - {name: sg1, type: i16, unit: count}
      - {name: sg3, type: i16, unit: count}
      - {name: sg5, type: i16, unit: count}
  # start-up frames (startup: true, period 0: exchanged once before the first cycle, not in the bus-load estimate)
  - {name: motor_sdo_request, id: 0x601, channel: main, direction: tx, length: 8, period_cycles: 0, canopen: true, startup: true,
     fields: [{name: command, type: u8}, {name: index, type: u16}, {name: subindex, type: u8}, {name: data, type: u32}]}  # SDO rx of node 1 (0x600 + 1)
  - {name: motor_sdo_response, id: 0x581, channel: main, direction: rx, length: 8, period_cycles: 0, canopen: true, startup: true,
     fields: [{name: command, type: u8}, {name: index, type: u16}, {name: subindex, type: u8}, {name: data, type: u32}]}  # SDO tx of node 1 (0x580 + 1)
  - {name: ati_read_matrix, id: 0x3E2, channel: ft, direction: tx, length: 1, period_cycles: 0, startup: true,
     fields: [{name: row, type: u8}]}                        # READ_MATRIX (base << 4) | 0x2: row 0-5 = Fx Fy Fz Tx Ty Tz
  - {name: ati_matrix_reply0, id: 0x3E2, channel: ft, direction: rx, length: 8, byte_order: big, period_cycles: 0, startup: true,
     fields: [{name: sg0, type: f32}, {name: sg1, type: f32}]}   # row entries for gauges 0, 1
  - {name: ati_matrix_reply1, id: 0x3E3, channel: ft, direction: rx, length: 8, byte_order: big, period_cycles: 0, startup: true,
     fields: [{name: sg2, type: f32}, {name: sg3, type: f32}]}
  - {name: ati_matrix_reply2, id: 0x3E4, channel: ft, direction: rx, length: 8, byte_order: big, period_cycles: 0, startup: true,
     fields: [{name: sg4, type: f32}, {name: sg5, type: f32}]}
  - {name: ati_read_serial, id: 0x3E5, channel: ft, direction: tx, length: 0, period_cycles: 0, startup: true, fields: []}  # READ_SERIAL 0x5
  - {name: ati_serial_reply, id: 0x3E5, channel: ft, direction: rx, length: 8, period_cycles: 0, startup: true,
     fields: [{name: c0, type: u8}, {name: c1, type: u8}, {name: c2, type: u8}, {name: c3, type: u8},
              {name: c4, type: u8}, {name: c5, type: u8}, {name: c6, type: u8}, {name: c7, type: u8}]}  # ASCII
  - {name: ati_read_countsperu, id: 0x3E7, channel: ft, direction: tx, length: 0, period_cycles: 0, startup: true, fields: []}  # READ_COUNTSPERU 0x7
  - {name: ati_countsperu_reply, id: 0x3E7, channel: ft, direction: rx, length: 8, byte_order: big, period_cycles: 0, startup: true,
     fields: [{name: counts_per_force, type: u32}, {name: counts_per_torque, type: u32}]}   # counts/N, counts/(N*m)
  - {name: ati_read_firmware, id: 0x3EF, channel: ft, direction: tx, length: 0, period_cycles: 0, startup: true, fields: []}  # READ_FIRMWARE_VERSION 0xF
  - {name: ati_firmware_reply, id: 0x3EF, channel: ft, direction: rx, length: 4, byte_order: big, period_cycles: 0, startup: true,
     fields: [{name: major, type: u8}, {name: minor, type: u8}, {name: build, type: u16}]}
