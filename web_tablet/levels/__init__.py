"""The bundled Science Birds levels of the slingshot task (data; `order.txt` gives the default order)."""
from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent
ORDER_FILE = HERE / "order.txt"


def bundled_level_paths() -> list[Path]:
    """The bundled level files in the default playing order (`order.txt`: one file name a line, `#` comments)."""
    names = [ln.split("#", 1)[0].strip() for ln in ORDER_FILE.read_text(encoding="utf-8").splitlines()]
    paths = [HERE / n for n in names if n]
    missing = [p.name for p in paths if not p.is_file()]
    if missing:
        raise FileNotFoundError(f"{ORDER_FILE}: lists missing level file(s): {', '.join(missing)}")
    return paths
