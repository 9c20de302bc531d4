"""Sessions of the bam stack: record a running graph to a rosbag2 (MCAP) bag and read it back.

- :mod:`.recorder_node` — the recorder node (run by :mod:`.record_command`: ``recorder``,
  ``bam record``): raw, reliable subscriptions to the 1 kHz streams, completeness by header
  stamps against the driver's own missed cycles, a drain of the queued backlog on stop;
- :mod:`.session_bag` — :class:`~bam_session.session_bag.SessionWriter` and ``read_session``;
- :mod:`.bag_arrays` — fast vectorized decoding of the fixed-layout stream messages.
"""
