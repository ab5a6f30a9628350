"""The Foxglove layout for session recordings: `teachpad log layout -o teachpad_layout.json`, then in
Foxglove *Layouts -> Import from file...* and open a `logs/*.mcap`.

Panels: a 3D view of Darwin (URDF layer reading this machine's `robot_assets/darwin.urdf`, posed by
`/tf`; the recording's own `/robot/model` shows the same geometry without the file: toggle it on), plots of the case library's growth and of Darwin's scores (`/learner/metrics`), the learned
weights (`/learner/weights`), state transitions of his emotion and of the session's events, and raw
views of the last retrieval and the last touch. Generated from `recording.topics`, so the topic and
field names cannot drift from what the recorder writes.
"""
from __future__ import annotations

import json
from pathlib import Path

from recording.topics import TOPICS
from recording.transforms import WORLD_FRAME


def _path(topic: str, field: str, label: str) -> dict:
    if topic not in TOPICS or field.split(".")[0] not in TOPICS[topic].schema["properties"]:
        raise ValueError(f"layout refers to {topic}.{field}, which the recorder does not write")
    return {"value": f"{topic}.{field}", "enabled": True, "timestampMethod": "receiveTime", "label": label}


def _plot(title: str, paths: list[dict]) -> dict:
    return {"title": title, "paths": paths, "showLegend": True, "legendDisplay": "floating",
            "xAxisVal": "timestamp", "showXAxisLabels": True, "showYAxisLabels": True, "isSynced": True}


def foxglove_layout(urdf_path: str | Path) -> dict:
    urdf = {"layerId": "foxglove.Urdf", "instanceId": "darwin", "label": "Darwin", "visible": True,
            "frameLocked": True, "sourceType": "filePath", "filePath": str(Path(urdf_path).resolve()),
            "url": "", "topic": "", "parameter": "", "framePrefix": "", "controlMode": "transforms",
            "displayMode": "visual", "fallbackColor": "#dddddd", "order": 2}
    grid = {"layerId": "foxglove.Grid", "instanceId": "floor", "label": "Floor", "visible": True,
            "frameLocked": True, "frameId": WORLD_FRAME, "size": 4, "divisions": 40, "lineWidth": 1,
            "color": "#8080807f", "position": [0, 0, 0], "rotation": [0, 0, 0], "order": 1}
    config = {
        "3D!darwin": {"followTf": WORLD_FRAME, "followMode": "follow-none",
                      "scene": {"meshUpAxis": "z_up", "transforms": {"showLabel": False, "axisScale": 0.3}},
                      "transforms": {}, "topics": {"/tf": {"visible": True}, "/robot/model": {"visible": False},
                                                  "/scene/room": {"visible": True}},
                      "layers": {"floor": grid, "darwin": urdf},
                      "cameraState": {"perspective": True, "distance": 1.6, "phi": 60, "thetaOffset": 200,
                                      "target": [0.2, 0, 0.5], "targetOffset": [0, 0, 0],
                                      "targetOrientation": [0, 0, 0, 1], "fovy": 45, "near": 0.01, "far": 100}},
        "Plot!growth": _plot("Case library", [
            _path("/learner/metrics", "library_size", "cases"),
            _path("/learner/metrics", "demonstrations", "demonstrations"),
            _path("/learner/metrics", "trials", "Darwin's trials")]),
        "Plot!scores": _plot("Darwin's scores", [
            _path("/learner/metrics", "last_trial_log_score", "log10(1 + score)"),
            _path("/learner/metrics", "mean_trial_log_score", "mean so far"),
            _path("/learner/metrics", "trial_success_rate", "levels cleared (share)")]),
        "Plot!weights": _plot("Retrieval weights", [
            _path("/learner/weights", "weights.score", "score"),
            _path("/learner/weights", "weights.pigs", "pigs"),
            _path("/learner/weights", "weights.pigsLeft", "pigs left"),
            _path("/learner/weights", "weights.birdsLeft", "birds left"),
            _path("/learner/weights", "weights.level", "level")]),
        "StateTransitions!moods": {"paths": [
            _path("/robot/behavior", "emotion", "Darwin's emotion"),
            _path("/session/event", "event", "session event"),
            _path("/session/mode", "mode", "mode")], "isSynced": True},
        "RawMessages!retrieval": {"topicPath": "/learner/retrieval", "diffEnabled": False, "expansion": "auto"},
        "RawMessages!touch": {"topicPath": "/tablet/touch", "diffEnabled": False, "expansion": "auto"},
    }
    layout = {
        "direction": "row", "splitPercentage": 45, "first": "3D!darwin",
        "second": {"direction": "column", "splitPercentage": 62,
                   "first": {"direction": "column", "splitPercentage": 50,
                             "first": {"direction": "row", "first": "Plot!growth", "second": "Plot!scores"},
                             "second": {"direction": "row", "first": "Plot!weights",
                                        "second": "StateTransitions!moods"}},
                   "second": {"direction": "row", "first": "RawMessages!retrieval",
                              "second": "RawMessages!touch"}},
    }
    return {"configById": config, "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1},
            "layout": layout}


def write_layout(out: str | Path, urdf_path: str | Path) -> None:
    Path(out).write_text(json.dumps(foxglove_layout(urdf_path), indent=2) + "\n", encoding="utf-8")
