"""The boot wait in the client: probes on injected time, held requests, STOP, reconnects."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st
from virtual import VirtualBench
from waiting import DEADLINE

from emulator import BoardConfig
from fap_console.bootwait import RETRY, WAITING, BootWait
from fap_console.config import ConsoleConfig
from fap_console.protocol import FastRead, ReadIn, ServoEcho, SetServo
from fap_console.state import LinkState

QUIET = ConsoleConfig(poll_hz=0)


@given(st.floats(min_value=0.1, max_value=10.0))
def test_probes_go_every_retry_and_stop_at_the_window(window: float) -> None:
    boot = BootWait(window)
    assert boot.start(0.0)
    sent = []
    t = 0.0
    while t < window + 1.0:
        if boot.probe_due(t):
            boot.probed(t)
            sent.append(t)
        boot.expired(t)
        t = round(t + 0.01, 6)
    assert sent[0] == 0.0
    assert all(b - a >= RETRY - 1e-9 for a, b in zip(sent, sent[1:], strict=False))
    assert all(s < window for s in sent)
    assert boot.missed and not boot.waiting


def test_zero_disables_it() -> None:
    assert not BootWait(0).start(0.0)


def test_a_booting_board_holds_requests_until_it_answers() -> None:
    v = VirtualBench(QUIET, BoardConfig(boot=1.5), boot_wait=True)
    v.model.reboot(0.0)
    outcomes = v.ask([ReadIn(0)])
    assert outcomes == [outcomes[0]] and not isinstance(outcomes[0], BaseException)
    assert v.core.link is LinkState.CONNECTED
    assert v.t >= 1.5
    waiting = [e for e in v.events if getattr(e, "state", None) is LinkState.WAITING]
    assert waiting and waiting[0].detail == WAITING
    # Nothing but boot reads went out before the board answered.
    tx = [e.frame for e in v.events if getattr(e, "dir", "") == "tx"]
    assert tx[:-1] == [FastRead()] * (len(tx) - 1) and tx[-1] == ReadIn(0)


def test_stop_during_the_boot_wait_goes_out_at_once() -> None:
    v = VirtualBench(QUIET, BoardConfig(boot=1.5), boot_wait=True)
    v.model.reboot(0.0)
    v.run(0.5)
    assert v.core.link is LinkState.WAITING
    v.core.stop(v.t, v.t)
    sent_at = v.t
    v.run(0.1)
    tx = [(e.t, e.frame) for e in v.events if getattr(e, "dir", "") == "tx" and e.t >= sent_at]
    # Not held for the boot wait: the first failsafe frame goes at once (the rest
    # follow it one by one, as the window is 1 and a deaf board answers none).
    assert tx[0][1] == SetServo(1, QUIET.failsafe[0])
    assert tx[0][0] - sent_at < 0.01


def test_the_owed_failsafe_after_a_reconnect_waits_for_the_board() -> None:
    v = VirtualBench(QUIET, BoardConfig(boot=1.0), boot_wait=True)
    v.run(0.1)
    assert v.core.link is LinkState.CONNECTED
    v.core.arm_now(v.t, v.t)
    v.run(0.2)
    v.core.link_down("board disconnected: virtual (unplugged)", v.t, v.t)
    v.model.reboot(v.t)
    back = v.t
    v.core.link_up(v.t, v.t)
    v.run(2.0)
    tx = [(e.t, e.frame) for e in v.events if getattr(e, "dir", "") == "tx" and e.t >= back]
    writes = [(t, f) for t, f in tx if isinstance(f, SetServo)]
    assert writes and writes[0][0] >= back + 1.0  # not into a board that cannot hear it
    assert all(isinstance(f, FastRead) for t, f in tx if t < writes[0][0])
    assert [f for _, f in writes[:4]] == [SetServo(i, f) for i, f in enumerate(QUIET.failsafe, 1)]
    echoes = [e.frame for e in v.events if isinstance(getattr(e, "frame", None), ServoEcho)]
    assert len(echoes) >= 8  # both batches answered


def test_a_reconnect_to_a_rebooting_board_waits_again(fapemu, make_client) -> None:
    bench = fapemu("baud=0&boot=800")
    c = make_client(bench.url, boot_wait=3.0)
    c.wait_for(lambda s: s.link is LinkState.WAITING, DEADLINE)
    c.wait_for(lambda s: s.link is LinkState.CONNECTED, DEADLINE)
    bench.board.unplug()
    c.wait_for(lambda s: s.link is LinkState.DISCONNECTED, DEADLINE)
    bench.board.replug()
    s = c.wait_for(lambda s: s.link is LinkState.WAITING, DEADLINE)
    assert s.link_detail == WAITING
    c.wait_for(lambda s: s.link is LinkState.CONNECTED, DEADLINE)
    assert c.request(ReadIn(0)) is not None
