"""Seeing results: replay in meshcat and figures in matplotlib."""
