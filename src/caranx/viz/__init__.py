"""Plots and pictures. Every function takes ``ax=None`` or returns a new figure; none shows it."""
