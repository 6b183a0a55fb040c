"""pyserial URL handlers provided by the emulator (`fapemu://`); see `emulator.register()`."""
