"""Replay: a capture file driven back through the client's logic on a virtual clock."""
