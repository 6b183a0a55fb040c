"""Offline emulator of the interface board: firmware model, wire model, ways to serve it."""
