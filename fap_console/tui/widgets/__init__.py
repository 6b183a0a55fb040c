"""The console's panes: sliders, read-backs, mode badges, log, traffic and status line."""
