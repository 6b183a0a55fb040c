"""Capture files: every byte of a session and the client's notes, one JSON line each.

records.py holds the format (`CaptureRecord`, `encode_record`, `parse_record`), the
writer (`CaptureWriter`, its failures, the closing summary) and the streamed reader
(`read_capture`, `CaptureLines`) that `decode`, `replay` and `captures` share.
"""
