"""Suite-wide fixtures: keep every run away from the user's real state directory."""

from __future__ import annotations

from pathlib import Path

import pytest

from fap_console.ports import register_emulator

register_emulator()  # as the CLI and create_app do: fapemu:// opens like any port


@pytest.fixture(autouse=True)
def _isolated_state_dir(
    tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch
) -> Path:
    """Captures and other state land in a temporary XDG state dir, never in ~/.local/state."""
    state = tmp_path_factory.mktemp("xdg-state")
    monkeypatch.setenv("XDG_STATE_HOME", str(state))
    return state
