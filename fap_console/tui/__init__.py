"""The Textual console: app, screens, widgets and styles (a view of client state)."""
