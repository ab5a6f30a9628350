"""The tablet's packets (docs/protocol.md): state, touch and shot result, built and parsed.

Builders take plain values (and a `Game` for the state) and return one XML document as text. Parsers
take text, refuse anything off-contract with `PacketError` naming the element and attribute, and
return a dataclass; a built packet parses back to the values it was built from.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from lxml import etree

from web_tablet.game import PHASES, Game, ShotOutcome
from web_tablet.structures import structures

MAX_PACKET_BYTES = 2_000_000
SOURCES = ("teacher", "robot")
BIRD_STATES = ("waiting", "ready", "flying")
REASONS = ("not-near-bird", "too-short", "backward", "bird-flying", "level-over")


class PacketError(ValueError):
    """A packet that breaks the protocol; the message names the element and attribute."""


def _f(v: float) -> str:
    return repr(float(v))


def _b(v: bool) -> str:
    return "true" if v else "false"


def _text(el: etree._Element) -> str:
    return etree.tostring(el, encoding="unicode")


# --- state ---------------------------------------------------------------------------------------

def state_packet(game: Game, seq: int, level_index: int = 0) -> str:
    """The whole visible game: level, attempt, score, birds, pigs, blocks, TNT with id, pose, health, and
    the structures they form (`web_tablet.structures`)."""
    root = etree.Element("state", seq=str(seq), time=_f(game.time), level=game.level.name,
                         levelIndex=str(level_index), attempt=str(game.attempt), score=str(game.score),
                         birdsLeft=str(game.birds_left), pigsLeft=str(game.pigs_left), phase=game.phase)
    sling = game.level.slingshot
    etree.SubElement(root, "slingshot", x=_f(sling.x), y=_f(sling.y), anchorX=_f(game.anchor[0]),
                     anchorY=_f(game.anchor[1]))
    groups = {k: etree.SubElement(root, k) for k in ("birds", "pigs", "blocks", "tnts")}
    for d in game.birds():
        if d.kind == "bird":
            etree.SubElement(groups["birds"], "bird", id=d.id, type=d.type, state=d.state, x=_f(d.x), y=_f(d.y))
    for t in game.things():
        pos, angle, health = t.body.position, _f(math.degrees(t.body.angle)), _f(t.health)
        if t.kind == "pig":
            etree.SubElement(groups["pigs"], "pig", id=t.id, type=t.type, x=_f(pos.x), y=_f(pos.y), angle=angle,
                             health=health)
        elif t.kind == "block":
            etree.SubElement(groups["blocks"], "block", id=t.id, type=t.type, material=t.material, x=_f(pos.x),
                             y=_f(pos.y), angle=angle, health=health)
        elif t.kind == "tnt":
            etree.SubElement(groups["tnts"], "tnt", id=t.id, x=_f(pos.x), y=_f(pos.y), angle=angle, health=health)
    found = structures(game)
    listed = etree.SubElement(root, "structures", count=str(len(found)))
    for st in found:
        cx, cy = st.centre
        etree.SubElement(listed, "structure", id=st.id, x=_f(round(cx, 4)), y=_f(round(cy, 4)),
                         width=_f(round(st.right - st.left, 4)), height=_f(round(st.top - st.bottom, 4)),
                         blocks=str(st.blocks), pigs=str(st.pigs), tnts=str(st.tnts))
    return _text(root)


@dataclass
class StatePacket:
    seq: int
    time: float
    level: str
    level_index: int
    attempt: int
    score: int
    birds_left: int
    pigs_left: int
    phase: str
    slingshot: dict
    birds: list[dict] = field(default_factory=list)
    pigs: list[dict] = field(default_factory=list)
    blocks: list[dict] = field(default_factory=list)
    tnts: list[dict] = field(default_factory=list)
    structures: list[dict] | None = None  # None: a packet from before structures were sent


# --- touch ---------------------------------------------------------------------------------------

def touch_packet(seq: int, time: float, source: str, level: str, attempt: int, start, end,
                 launch: tuple[float, float] | None, reason: str | None = None,
                 aim: tuple[float, float] | None = None) -> str:
    """A finished drag: `start`/`end` are (x px, y px, t s); `launch` (angle, power) if accepted, else
    None with the `reason`; `aim`, for an accepted launch, where its flight first meets the world."""
    if source not in SOURCES:
        raise PacketError(f"touch@source {source!r} is not one of {', '.join(SOURCES)}")
    if (launch is None) == (reason is None):
        raise PacketError("touch/launch needs either a launch (angle, power) or a refusal reason")
    if reason is not None and reason not in REASONS:
        raise PacketError(f"touch/launch@reason {reason!r} is not one of {', '.join(REASONS)}")
    root = etree.Element("touch", seq=str(seq), time=_f(time), source=source, level=level, attempt=str(attempt))
    for tag, (x, y, t) in (("start", start), ("end", end)):
        etree.SubElement(root, tag, x=_f(x), y=_f(y), t=_f(t))
    if launch is not None:
        el = etree.SubElement(root, "launch", accepted="true", angle=_f(launch[0]), power=_f(launch[1]))
        if aim is not None:
            etree.SubElement(el, "aim", x=_f(aim[0]), y=_f(aim[1]))
    else:
        etree.SubElement(root, "launch", accepted="false", reason=reason)
    return _text(root)


@dataclass
class TouchPacket:
    seq: int
    time: float
    source: str
    level: str
    attempt: int
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    accepted: bool
    angle: float | None = None
    power: float | None = None
    reason: str | None = None
    aim: tuple[float, float] | None = None  # where the launch's flight first meets the world


# --- shot result ---------------------------------------------------------------------------------

def shot_result_packet(seq: int, time: float, level: str, touch_seq: int, outcome: ShotOutcome) -> str:
    """The resolved shot: what it gained and how the level stands afterwards."""
    root = etree.Element("shotResult", seq=str(seq), time=_f(time), level=level, attempt=str(outcome.attempt),
                         touchSeq=str(touch_seq), scoreGained=str(outcome.score_gained), score=str(outcome.score),
                         pigsKilled=str(outcome.pigs_killed), blocksDestroyed=str(outcome.blocks_destroyed),
                         won=_b(outcome.won), lost=_b(outcome.lost), birdsLeft=str(outcome.birds_left),
                         simSeconds=_f(outcome.sim_seconds))
    return _text(root)


@dataclass
class ShotResultPacket:
    seq: int
    time: float
    level: str
    attempt: int
    touch_seq: int
    score_gained: int
    score: int
    pigs_killed: int
    blocks_destroyed: int
    won: bool
    lost: bool
    birds_left: int
    sim_seconds: float


# --- parsing -------------------------------------------------------------------------------------

def _parse_root(text: str | bytes, expected: str | None = None) -> etree._Element:
    raw = text.encode("utf-8") if isinstance(text, str) else bytes(text)
    if len(raw) > MAX_PACKET_BYTES:
        raise PacketError(f"packet is {len(raw)} bytes, over the {MAX_PACKET_BYTES}-byte limit")
    if b"<!DOCTYPE" in raw or b"<!ENTITY" in raw:
        raise PacketError("packet contains a DTD or entity declaration (not allowed)")
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False)
    try:
        root = etree.fromstring(raw, parser)
    except etree.XMLSyntaxError as e:
        line, col = e.position
        msg = re.sub(r", line \d+, column \d+$", "", e.msg)
        raise PacketError(f"packet is not well-formed XML at {line}:{col}: {msg}") from None
    if expected is not None and root.tag != expected:
        raise PacketError(f"expected a <{expected}> packet, got <{root.tag}>")
    return root


def _path(el) -> str:
    names = []
    while el is not None:
        names.append(el.tag)
        el = el.getparent()
    return "/".join(reversed(names))


def _attr(el, name: str) -> str:
    v = el.get(name)
    if v is None:
        raise PacketError(f"{_path(el)}@{name} is missing")
    return v


def _int(el, name: str, lo: int = 0) -> int:
    raw = _attr(el, name)
    try:
        v = int(raw)
    except ValueError:
        raise PacketError(f"{_path(el)}@{name}={raw!r} is not an integer") from None
    if v < lo:
        raise PacketError(f"{_path(el)}@{name}={v} is below {lo}")
    return v


def _float(el, name: str, lo: float = -math.inf, hi: float = math.inf) -> float:
    raw = _attr(el, name)
    try:
        v = float(raw)
    except ValueError:
        raise PacketError(f"{_path(el)}@{name}={raw!r} is not a number") from None
    if not math.isfinite(v):
        raise PacketError(f"{_path(el)}@{name}={raw!r} is not finite")
    if not lo <= v <= hi:
        raise PacketError(f"{_path(el)}@{name}={raw!r} is outside [{lo:g}, {hi:g}]")
    return v


def _choice(el, name: str, options) -> str:
    v = _attr(el, name)
    if v not in options:
        raise PacketError(f"{_path(el)}@{name}={v!r} is not one of {', '.join(options)}")
    return v


def _bool(el, name: str) -> bool:
    return _choice(el, name, ("true", "false")) == "true"


def _child(el, tag: str):
    c = el.find(tag)
    if c is None:
        raise PacketError(f"{_path(el)}/{tag} is missing")
    return c


def parse_state_packet(text) -> StatePacket:
    root = _parse_root(text, "state")
    s = _child(root, "slingshot")
    p = StatePacket(seq=_int(root, "seq"), time=_float(root, "time", 0.0), level=_attr(root, "level"),
                    level_index=_int(root, "levelIndex"), attempt=_int(root, "attempt"),
                    score=_int(root, "score"), birds_left=_int(root, "birdsLeft"),
                    pigs_left=_int(root, "pigsLeft"), phase=_choice(root, "phase", PHASES),
                    slingshot={k: _float(s, k) for k in ("x", "y", "anchorX", "anchorY")})
    for el in _child(root, "birds").findall("bird"):
        p.birds.append({"id": _attr(el, "id"), "type": _attr(el, "type"),
                        "state": _choice(el, "state", BIRD_STATES), "x": _float(el, "x"), "y": _float(el, "y")})
    for el in _child(root, "pigs").findall("pig"):
        p.pigs.append({"id": _attr(el, "id"), "type": _attr(el, "type"), "x": _float(el, "x"),
                       "y": _float(el, "y"), "angle": _float(el, "angle"), "health": _float(el, "health", 0, 1)})
    for el in _child(root, "blocks").findall("block"):
        p.blocks.append({"id": _attr(el, "id"), "type": _attr(el, "type"), "material": _attr(el, "material"),
                         "x": _float(el, "x"), "y": _float(el, "y"), "angle": _float(el, "angle"),
                         "health": _float(el, "health", 0, 1)})
    for el in _child(root, "tnts").findall("tnt"):
        p.tnts.append({"id": _attr(el, "id"), "x": _float(el, "x"), "y": _float(el, "y"),
                       "angle": _float(el, "angle"), "health": _float(el, "health", 0, 1)})
    if p.pigs_left != len(p.pigs):
        raise PacketError(f"state@pigsLeft={p.pigs_left} but the packet lists {len(p.pigs)} pig elements")
    listed = root.find("structures")
    if listed is not None:
        p.structures = [{"id": _attr(el, "id"), "x": _float(el, "x"), "y": _float(el, "y"),
                         "width": _float(el, "width", 0.0), "height": _float(el, "height", 0.0),
                         **{k: _int(el, k) for k in ("blocks", "pigs", "tnts")}}
                        for el in listed.findall("structure")]
        if _int(listed, "count") != len(p.structures):
            raise PacketError(f"state/structures@count={listed.get('count')} but the packet lists "
                              f"{len(p.structures)} structure elements")
    return p


def parse_touch_packet(text) -> TouchPacket:
    root = _parse_root(text, "touch")
    points = []
    for tag in ("start", "end"):
        el = _child(root, tag)
        points.append((_float(el, "x"), _float(el, "y"), _float(el, "t", 0.0)))
    launch = _child(root, "launch")
    p = TouchPacket(seq=_int(root, "seq"), time=_float(root, "time", 0.0), source=_choice(root, "source", SOURCES),
                    level=_attr(root, "level"), attempt=_int(root, "attempt"), start=points[0], end=points[1],
                    accepted=_bool(launch, "accepted"))
    if p.accepted:
        p.angle = _float(launch, "angle", -90.0, 90.0)
        if p.angle == -90.0:
            raise PacketError("touch/launch@angle=-90.0 is outside (-90, 90]")
        p.power = _float(launch, "power", 0.0, 1.0)
        aim = launch.find("aim")
        if aim is not None:
            p.aim = (_float(aim, "x"), _float(aim, "y"))
    else:
        p.reason = _choice(launch, "reason", REASONS)
    return p


def parse_shot_result_packet(text) -> ShotResultPacket:
    root = _parse_root(text, "shotResult")
    return ShotResultPacket(seq=_int(root, "seq"), time=_float(root, "time", 0.0), level=_attr(root, "level"),
                            attempt=_int(root, "attempt"), touch_seq=_int(root, "touchSeq"),
                            score_gained=_int(root, "scoreGained"), score=_int(root, "score"),
                            pigs_killed=_int(root, "pigsKilled"), blocks_destroyed=_int(root, "blocksDestroyed"),
                            won=_bool(root, "won"), lost=_bool(root, "lost"), birds_left=_int(root, "birdsLeft"),
                            sim_seconds=_float(root, "simSeconds", 0.0))


PARSERS = {"state": parse_state_packet, "touch": parse_touch_packet, "shotResult": parse_shot_result_packet}


def parse_packet(text):
    """Parse any of the three packets by its root element."""
    root = _parse_root(text)
    if root.tag not in PARSERS:
        raise PacketError(f"unknown packet <{root.tag}>; expected one of {', '.join(PARSERS)}")
    return PARSERS[root.tag](text)
