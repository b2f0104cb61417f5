"""Acoustics: PyRAM transmission-loss fields, their cache and lookup, the passive sonar equation."""

from bot_env.acoustics.field import FieldLookupError, TLField
from bot_env.acoustics.settings import FieldGrid, SolverSettings

__all__ = ["FieldGrid", "FieldLookupError", "SolverSettings", "TLField"]
