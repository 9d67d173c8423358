"""Figures and video of runs."""

import matplotlib

# Figures are written to files, headless: never ask for a display.
matplotlib.use("Agg")
