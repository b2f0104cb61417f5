"""The world's moving parts: geometry of bearings and Doppler, target motion, the carrier."""
