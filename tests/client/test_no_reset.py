"""--no-reset: a local device opens with DTR and RTS already low (set before open())."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

from fap_console.link.thread import open_port


@pytest.fixture
def pty_path() -> Iterator[str]:
    controller, device = os.openpty()
    yield os.ttyname(device)
    os.close(controller)
    os.close(device)


def test_no_reset_opens_with_dtr_and_rts_low(pty_path: str) -> None:
    port = open_port(pty_path, no_reset=True)
    try:
        assert port.is_open
        assert (port.dtr, port.rts) == (False, False)
    finally:
        port.close()


def test_by_default_the_lines_are_raised_as_pyserial_does(pty_path: str) -> None:
    port = open_port(pty_path)
    try:
        assert (port.dtr, port.rts) == (True, True)
    finally:
        port.close()


def test_urls_ignore_it() -> None:
    port = open_port("fapemu://?baud=0", no_reset=True)
    try:
        assert port.is_open
    finally:
        port.close()


def test_the_command_line_takes_it(pty_path: str) -> None:
    from fap_console.cli import main

    # Nothing answers on this pty: the open itself is what is checked (exit 1: no reply).
    assert main(["read", "--port", pty_path, "--no-reset", "--no-record", "--boot-wait", "0"]) == 1
