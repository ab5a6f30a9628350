"""Reading the robot's JSON data files (scene, behaviours): size-limited, UTF-8, and every error names
the file and, for a syntax error, its line and column."""
from __future__ import annotations

import json
from pathlib import Path


def load_json(path: Path, max_bytes: int, error: type[Exception]):
    """The parsed JSON document at `path`, or `error(message)` naming the place."""
    source = str(path)
    data = Path(path).read_bytes()
    if len(data) > max_bytes:
        raise error(f"{source}: larger than {max_bytes} bytes")
    try:
        return json.loads(data.decode("utf-8"))
    except json.JSONDecodeError as e:
        raise error(f"{source}:{e.lineno}:{e.colno}: {e.msg}") from None
    except UnicodeDecodeError as e:
        raise error(f"{source}: not UTF-8 ({e.reason} at byte {e.start})") from None
