"""The headless subcommands of `fap-console`, one module each, loaded on demand by cli.py."""
