"""Dialogs over the main screen: help, arm confirmation, exact value entry, port picker."""
