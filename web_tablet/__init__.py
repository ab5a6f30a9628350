"""The virtual tablet: a Science-Birds-compatible slingshot game on pymunk, its level files, scoring,
the packets it sends (state, touch, shot result), the drag <-> launch gesture mapping, a Pillow
renderer of its screen, the bundled levels and the default feature spec of the slingshot task."""
from pathlib import Path

DEFAULT_SPEC_PATH = Path(__file__).resolve().parent / "default_spec.xml"  # the workstation's and the bench's
