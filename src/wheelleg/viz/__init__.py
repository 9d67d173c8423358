"""Figures and video of runs."""

import os
import sys

# Figures are written to files, headless: never ask for a display. Said so without
# importing matplotlib here: a run without plots, or a video, never needs it.
if "matplotlib" in sys.modules:
    sys.modules["matplotlib"].use("Agg")
else:
    os.environ["MPLBACKEND"] = "Agg"
