"""The registry of the speed sections bench owns: name -> function returning measurements."""
from __future__ import annotations

SECTIONS: dict = {}
