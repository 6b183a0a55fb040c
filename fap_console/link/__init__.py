"""The link: everything that touches a port, and the failsafe that needs nothing else.

- thread.py: `Link`, the one thread that owns the pyserial port (`serial_for_url`):
  open, write, `read(in_waiting or 1)`, disconnect detection, reconnect with
  backoff; it calls a narrow `LinkHandler` (as pyserial's threaded `Protocol`);
- failsafe.py: the minimal path (the failsafe's fixed bytes, written straight to
  the port after an internal error) and its `FaultReport`;
- crash.py: the crash file a contained internal error leaves;
- ports/: listing ports, URL schemes, access checks, `register_emulator()`.
"""
