"""The papers reproduced (seed 000, seed 001) and the fault suite calibrated by effect."""
