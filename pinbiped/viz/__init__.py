"""Viewing: meshcat scenes (live server or one-file HTML) and matplotlib figures."""
