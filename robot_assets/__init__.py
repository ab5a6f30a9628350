"""Data only: Darwin's URDF (primitive geometry, real dimensions), the table and tablet dimensions and
the behaviour keyframes. `path(name)` finds a file here whether installed or in a checkout."""
from pathlib import Path

HERE = Path(__file__).resolve().parent


def path(name: str) -> Path:
    """The absolute path of a data file in robot_assets/."""
    return HERE / name
