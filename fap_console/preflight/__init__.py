"""The pre-flight bench check: board, switch, sticks, servos and failsafe, guided and recorded.

`model` holds the results, `sticks` the sans-I/O stick analysis, `report` writes
report.md / report.json / report.xml, `runner` runs the steps against a
`BoardClient` with a `Person` (the headless prompter or the TUI screen).
"""

from .model import STEPS, Report, StepReport

__all__ = ["STEPS", "Report", "StepReport"]
