"""The world's moving parts: the measurement model (bearings, Doppler), targets, the carrier."""
