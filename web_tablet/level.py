"""Science Birds level files: read the real, messy ones, and write the format Science Birds loads.

Reading is forgiving where the Unity loader was (it reads forward and stops at `</GameObjects>`) and
strict where a file has no usable level. What the reader repairs is listed in `Level.repairs`:
- the declared encoding is ignored; a BOM (or NUL pattern) picks UTF-16, anything else is UTF-8;
- `<Camera ...>` / `<Slingshot ...>` start tags that are never closed are closed in place; a file where
  they are closed late (the rest of the level nested inside them) is read by element, not by nesting;
- the legacy 2016 form (`<BirdsAmount>N</BirdsAmount>`, no Camera, Slingshot or bird types) gets N red
  birds, the generator's camera and slingshot, and a width wide enough for its objects;
- objects sunk into the ground are lifted onto it; a decimal comma (`5,25`) is read as a point.
Unknown elements are ignored with a warning. Bad values (unknown types or materials, NaN, huge numbers)
raise `LevelError`, whose message is `FILE:LINE[:COL]: message`.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

from lxml import etree

from web_tablet import catalog

MAX_BYTES = 2_000_000           # real levels are < 30 kB
MAX_OBJECTS = 2000
MAX_BIRDS = 50
MAX_COORD = 500.0               # |x|, |y| in units; the widest real level is 52.5 wide
MAX_WIDTH = 20                  # Level@width tiles
MAX_SCALE = 200.0               # platform scaleX / scaleY
MAX_ROTATION = 1e6

LEAF_TAGS = ("Camera", "Slingshot", "Bird", "Block", "Pig", "TNT", "Platform", "Score", "ScenarioID")
IGNORED_TAGS = ("BoundingRect", "assetBundle", "ExternalAgent", "Novelty", "Trigger")
LEGACY_CAMERA = (0.0, 2.0, 20.0, 30.0)        # IratusAves-era generator defaults
LEGACY_SLINGSHOT = (-8.0, -2.5)
DEFAULT_CAMERA = (0.0, -1.0, 15.0, 17.5)      # SB-orig hand-made levels
DEFAULT_SLINGSHOT = (-5.0, -2.5)
GROUND_TOLERANCE = 0.02
DEFAULT_BIRD = "BirdRed"


class LevelError(Exception):
    """A level file that cannot be played; str(e) is `FILE:LINE[:COL]: message` (just `FILE: message`
    when the whole file is at fault: unreadable or over the size limit)."""

    def __init__(self, source: str, line: int | None, message: str, col: int | None = None):
        self.source, self.line, self.col, self.message = source, line, col, message
        where = source if line is None else f"{source}:{line}" + (f":{col}" if col else "")
        super().__init__(f"{where}: {message}")


@dataclass
class Camera:
    x: float
    y: float
    min_width: float
    max_width: float


@dataclass
class Slingshot:
    x: float
    y: float

    @property
    def anchor(self) -> tuple[float, float]:
        """Where the bird rests before the pull: the launch anchor."""
        return (self.x + catalog.ANCHOR_OFFSET[0], self.y + catalog.ANCHOR_OFFSET[1])


@dataclass
class LevelObject:
    kind: str            # block, pig, tnt, platform
    type: str
    material: str        # blocks only; "" otherwise
    x: float
    y: float
    rotation: float = 0.0   # degrees, counter-clockwise
    scale_x: float = 1.0
    scale_y: float = 1.0
    line: int = 0

    def extent(self) -> tuple[float, float]:
        """Half width and half height of the rotated collider's bounding box."""
        w, h = catalog.object_extent(self.kind, self.type, self.scale_x, self.scale_y)
        if self.kind == "pig" or (self.kind == "block" and catalog.BLOCK_TYPES[self.type].shape == "circle"):
            return w / 2, h / 2
        a = math.radians(self.rotation)
        c, s = abs(math.cos(a)), abs(math.sin(a))
        return (w * c + h * s) / 2, (w * s + h * c) / 2


@dataclass
class Level:
    name: str
    path: str
    width: int
    camera: Camera
    birds: list[str]
    slingshot: Slingshot
    blocks: list[LevelObject] = field(default_factory=list)
    pigs: list[LevelObject] = field(default_factory=list)
    tnts: list[LevelObject] = field(default_factory=list)
    platforms: list[LevelObject] = field(default_factory=list)
    repairs: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    high_score: int = 0
    scenario_id: str | None = None
    schema: str = "classic"   # classic (SB-orig), fork (SB-ANU / SB-PhyQ: <Score>), legacy (<BirdsAmount>)

    @property
    def half_width(self) -> float:
        """Objects beyond +-half_width leave the world."""
        return self.width * catalog.TILE_WIDTH / 2

    def objects(self) -> list[LevelObject]:
        return [*self.blocks, *self.pigs, *self.tnts, *self.platforms]

    def blocks_by_material(self) -> dict[str, int]:
        counts = {m: 0 for m in catalog.MATERIALS}
        for b in self.blocks:
            counts[b.material] += 1
        return counts

    def to_xml(self) -> str:
        """The level in the layout Science Birds loads: canonical order, one element per line, every
        leaf self-closed, `<Score>` included (SB-ANU / SB-PhyQ need it, SB-orig skips it)."""
        lines = ['<?xml version="1.0" encoding="utf-8"?>', f'<Level width="{self.width}">']
        c = self.camera
        lines.append(f'  <Camera x="{_num(c.x)}" y="{_num(c.y)}" minWidth="{_num(c.min_width)}" '
                     f'maxWidth="{_num(c.max_width)}" />')
        lines.append(f'  <Score highScore="{self.high_score}" />')
        lines.append("  <Birds>")
        lines += [f'    <Bird type="{b}" />' for b in self.birds]
        lines.append("  </Birds>")
        lines.append(f'  <Slingshot x="{_num(self.slingshot.x)}" y="{_num(self.slingshot.y)}" />')
        lines.append("  <GameObjects>")
        for o in self.blocks:
            lines.append(f'    <Block type="{o.type}" material="{o.material}" x="{_num(o.x)}" '
                         f'y="{_num(o.y)}" rotation="{_num(o.rotation)}" />')
        for o in self.pigs:
            lines.append(f'    <Pig type="{o.type}" material="" x="{_num(o.x)}" y="{_num(o.y)}" '
                         f'rotation="{_num(o.rotation)}" />')
        for o in self.tnts:
            lines.append(f'    <TNT type="" x="{_num(o.x)}" y="{_num(o.y)}" rotation="{_num(o.rotation)}" />')
        for o in self.platforms:
            lines.append(f'    <Platform type="Platform" material="" x="{_num(o.x)}" y="{_num(o.y)}" '
                         f'rotation="{_num(o.rotation)}" scaleX="{_num(o.scale_x)}" '
                         f'scaleY="{_num(o.scale_y)}" />')
        lines.append("  </GameObjects>")
        lines.append("</Level>")
        return "\n".join(lines) + "\n"


def _num(v: float) -> str:
    return repr(float(v))


# --- reading -------------------------------------------------------------------------------------

def load_level(path) -> Level:
    """Read a level file; `LevelError` names the file and line when it has no usable level."""
    p = Path(path)
    source = str(path)
    try:
        size = p.stat().st_size
        if size > MAX_BYTES:
            raise LevelError(source, None, f"file is {size} bytes, over the {MAX_BYTES}-byte limit for a level")
        with open(p, "rb") as f:
            data = f.read(MAX_BYTES + 1)
    except OSError as e:
        raise LevelError(source, None, f"cannot read the file: {e.strerror or e}") from None
    return parse_level(data, source)


def parse_level(data: bytes, source: str = "<level>") -> Level:
    """Parse level bytes (`source` names them in errors)."""
    if len(data) > MAX_BYTES:
        raise LevelError(source, None, f"level is {len(data)} bytes, over the {MAX_BYTES}-byte limit")
    repairs: list[str] = []
    text = _decode(data, source, repairs)
    if not text.strip():
        raise LevelError(source, 1, "file is empty")
    _refuse_dtd(text, source)
    root = _parse_xml(text, source, repairs)
    return _read_level(root, source, repairs)


def _decode(data: bytes, source: str, repairs: list[str]) -> str:
    if data.startswith((b"\xfe\xff", b"\xff\xfe")):
        codec = "utf-16"
    elif data.startswith(b"\xef\xbb\xbf"):
        codec = "utf-8-sig"
    elif len(data) >= 4 and data[0] == 0 and data[2] == 0 and data[1] and data[3]:
        codec = "utf-16-be"
    elif len(data) >= 4 and data[1] == 0 and data[3] == 0 and data[0] and data[2]:
        codec = "utf-16-le"
    else:
        codec = "utf-8"
    try:
        text = data.decode(codec)
    except UnicodeDecodeError as e:
        line = data[:e.start].count(b"\n") + 1
        raise LevelError(source, line, f"not a text level file (byte 0x{data[e.start]:02x} at offset "
                                       f"{e.start} is not valid {codec})") from None
    bad = re.search(r"[\x00-\x08\x0b\x0c\x0e-\x1f]", text)
    if bad:
        line, col = _line_col(text, bad.start())
        raise LevelError(source, line, f"not a text level file (control character "
                                       f"0x{ord(bad.group()):02x})", col)
    declared = re.match(r"\s*<\?xml[^>]*encoding\s*=\s*[\"']([^\"']+)", text)
    if declared and _family(declared.group(1)) != _family(codec):
        repairs.append(f"declares encoding {declared.group(1)} but is {codec}; read as {codec}")
    return text


def _family(encoding: str) -> str:
    e = encoding.lower().replace("_", "-")
    if e.startswith(("utf-16", "ucs-2", "unicode")):
        return "utf-16"
    return "utf-8" if e.startswith(("utf-8", "ascii", "us-ascii")) else e


def _line_col(text: str, offset: int) -> tuple[int, int]:
    line = text.count("\n", 0, offset) + 1
    return line, offset - (text.rfind("\n", 0, offset) + 1) + 1


def _refuse_dtd(text: str, source: str) -> None:
    m = re.search(r"<!(DOCTYPE|ENTITY)", text)
    if m:
        line, col = _line_col(text, m.start())
        raise LevelError(source, line, f"<!{m.group(1)}> is not allowed in a level file "
                                       "(no DTDs or entities)", col)


def _parser() -> etree.XMLParser:
    # encoding= overrides the declared one, which real files get wrong (decoding was done above)
    return etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False,
                           remove_comments=True, remove_pis=True, encoding="utf-8")


def _strict(text: str) -> etree._Element:
    return etree.fromstring(text.encode("utf-8"), _parser())


def _parse_xml(text: str, source: str, repairs: list[str]) -> etree._Element:
    try:
        return _strict(text)
    except etree.XMLSyntaxError as first:
        fixed, closed = _close_leaf_tags(text)
        if closed:
            try:
                root = _strict(fixed)
            except etree.XMLSyntaxError:
                pass
            else:
                repairs.extend(f"line {line}: <{tag}> start tag never closed; closed it in place"
                               for tag, line in closed)
                return root
        line, col = first.position
        msg = re.sub(r", line \d+, column \d+$", "", first.msg)
        raise LevelError(source, line, f"not well-formed XML: {msg}", col) from None


_START_TAG = re.compile(r"<(%s)\b([^<>]*?)(/?)>" % "|".join(LEAF_TAGS))


def _close_leaf_tags(text: str) -> tuple[str, list[tuple[str, int]]]:
    """Self-close leaf start tags that no end tag follows (`<Camera ...>` then `<Birds>`)."""
    closed: list[tuple[str, int]] = []
    out, pos = [], 0
    for m in _START_TAG.finditer(text):
        if m.group(3):
            continue
        following = re.match(r"[^<]*</%s\s*>" % m.group(1), text[m.end():])
        if following:
            continue
        out.append(text[pos:m.end() - 1] + "/>")
        pos = m.end()
        closed.append((m.group(1), text.count("\n", 0, m.start()) + 1))
    out.append(text[pos:])
    return "".join(out), closed


class _Reader:
    """Collects the level from elements in document order, whatever their nesting."""

    def __init__(self, source: str, repairs: list[str]):
        self.source, self.repairs, self.warnings = source, repairs, []
        self.camera: Camera | None = None
        self.slingshot: Slingshot | None = None
        self.birds: list[str] = []
        self.birds_amount: int | None = None
        self.objects: dict[str, list[LevelObject]] = {"block": [], "pig": [], "tnt": [], "platform": []}
        self.high_score = 0
        self.scenario_id: str | None = None
        self.fork_elements = False

    def error(self, el, message: str) -> LevelError:
        return LevelError(self.source, el.sourceline, message)

    def num(self, el, attr: str, default: float | None = None, lo: float = -MAX_COORD,
            hi: float = MAX_COORD) -> float:
        raw = el.get(attr)
        if raw is None or (raw.strip() == "" and default is not None):
            if default is None:
                raise self.error(el, f"<{el.tag}> has no {attr} attribute")
            return default
        text = raw.strip()
        if re.fullmatch(r"[-+]?\d+,\d+", text):     # written on a comma-decimal machine (.NET culture)
            text = text.replace(",", ".")
            self.repairs.append(f"line {el.sourceline}: <{el.tag}> {attr}={raw!r} read as {text} (decimal comma)")
        try:
            v = float(text)
        except ValueError:
            raise self.error(el, f"<{el.tag}> {attr}={raw!r} is not a number") from None
        if not math.isfinite(v):
            raise self.error(el, f"<{el.tag}> {attr}={raw!r} is not a finite number")
        if not lo <= v <= hi:
            raise self.error(el, f"<{el.tag}> {attr}={raw!r} is outside [{lo:g}, {hi:g}]")
        return v

    def read(self, el) -> None:
        tag = el.tag
        handler = getattr(self, f"on_{tag}", None)
        if handler is not None:
            handler(el)
        elif tag in IGNORED_TAGS:
            self.warnings.append(f"line {el.sourceline}: <{tag}> ignored (not part of a playable level)")
        elif tag not in ("Level", "Birds", "GameObjects"):
            self.warnings.append(f"line {el.sourceline}: unknown element <{tag}> ignored")
        self.check_parent(el)

    def check_parent(self, el) -> None:
        expected = {"Bird": "Birds", "Block": "GameObjects", "Pig": "GameObjects", "TNT": "GameObjects",
                    "Platform": "GameObjects"}.get(el.tag, "Level")
        parent = el.getparent()
        known = el.tag in LEAF_TAGS or el.tag in ("Birds", "GameObjects", "BirdsAmount")
        if known and parent is not None and parent.tag != expected:
            self.repairs.append(f"line {el.sourceline}: <{el.tag}> found inside <{parent.tag}> "
                                f"(a tag closed late); read as if inside <{expected}>")

    def on_Camera(self, el) -> None:
        if self.camera is not None:
            self.warnings.append(f"line {el.sourceline}: second <Camera> ignored")
            return
        lo, hi = 1e-3, 10 * MAX_COORD
        min_w = self.num(el, "minWidth", 20.0, lo, hi)
        max_w = self.num(el, "maxWidth", max(min_w, 30.0), lo, hi)
        if max_w < min_w:
            raise self.error(el, f"<Camera> maxWidth {max_w:g} is below minWidth {min_w:g}")
        self.camera = Camera(self.num(el, "x", 0.0), self.num(el, "y", 0.0), min_w, max_w)

    def on_Slingshot(self, el) -> None:
        if self.slingshot is not None:
            self.warnings.append(f"line {el.sourceline}: second <Slingshot> ignored")
            return
        self.slingshot = Slingshot(self.num(el, "x"), self.num(el, "y"))

    def on_Bird(self, el) -> None:
        t = (el.get("type") or "").strip()
        if not t:
            t = DEFAULT_BIRD
            self.repairs.append(f"line {el.sourceline}: <Bird> without a type: {t}, the default")
        if t not in catalog.BIRD_TYPES:
            raise self.error(el, f"<Bird> type {t!r} is unknown; known: {', '.join(catalog.BIRD_TYPES)}")
        if len(self.birds) >= MAX_BIRDS:
            raise self.error(el, f"more than {MAX_BIRDS} birds")
        self.birds.append(t)

    def on_BirdsAmount(self, el) -> None:
        raw = (el.text or "").strip()
        if not raw.isdigit() or not 1 <= int(raw) <= MAX_BIRDS:
            raise self.error(el, f"<BirdsAmount> {raw!r} is not a bird count in 1..{MAX_BIRDS}")
        self.birds_amount = int(raw)

    def on_Score(self, el) -> None:
        self.fork_elements = True
        self.high_score = int(self.num(el, "highScore", 0.0, 0, 1e12))

    def on_ScenarioID(self, el) -> None:
        self.fork_elements = True
        self.scenario_id = (el.get("scenarioID") or el.text or "").strip() or None

    def add(self, el, kind: str, type_: str, material: str = "", scale_x=1.0, scale_y=1.0) -> None:
        if sum(len(v) for v in self.objects.values()) >= MAX_OBJECTS:
            raise self.error(el, f"more than {MAX_OBJECTS} objects")
        rotation = self.num(el, "rotation", 0.0, -MAX_ROTATION, MAX_ROTATION)
        self.objects[kind].append(LevelObject(kind, type_, material, self.num(el, "x"), self.num(el, "y"),
                                              rotation, scale_x, scale_y, el.sourceline))

    def on_Block(self, el) -> None:
        t = (el.get("type") or "").strip()
        if t not in catalog.BLOCK_TYPES:
            raise self.error(el, f"<Block> type {t!r} is unknown; known: {', '.join(catalog.BLOCK_TYPES)}")
        m = (el.get("material") or "").strip()
        if m not in catalog.MATERIALS:
            raise self.error(el, f"<Block> material {m!r} is unknown; known: {', '.join(catalog.MATERIALS)}")
        self.add(el, "block", t, m)

    def on_Pig(self, el) -> None:
        t = (el.get("type") or "").strip()
        t = catalog.PIG_ALIASES.get(t, t)
        if t not in catalog.PIG_TYPES:
            raise self.error(el, f"<Pig> type {t!r} is unknown; known: {', '.join(catalog.PIG_TYPES)}")
        self.add(el, "pig", t)

    def on_TNT(self, el) -> None:
        self.add(el, "tnt", "TNT")

    def on_Platform(self, el) -> None:
        sx = self.num(el, "scaleX", 1.0, 1e-3, MAX_SCALE)
        sy = self.num(el, "scaleY", 1.0, 1e-3, MAX_SCALE)
        self.add(el, "platform", "Platform", "", sx, sy)


def _read_level(root, source: str, repairs: list[str]) -> Level:
    if root.tag != "Level":
        raise LevelError(source, root.sourceline, f"root element is <{root.tag}>, expected <Level>")
    r = _Reader(source, repairs)
    for el in root.iter(tag=etree.Element):
        r.read(el)
    width_given = root.get("width") is not None
    width = int(r.num(root, "width", 1.0, 1, MAX_WIDTH)) if width_given else 1
    if width_given and float(root.get("width")) != width:
        raise LevelError(source, root.sourceline, f"<Level> width={root.get('width')!r} is not a whole number")
    legacy = r.birds_amount is not None and not r.birds
    if legacy:
        r.birds = [DEFAULT_BIRD] * r.birds_amount
        repairs.append(f"legacy <BirdsAmount>{r.birds_amount}</BirdsAmount>: {r.birds_amount} red birds")
    if not r.birds:
        raise LevelError(source, root.sourceline, "the level has no birds (no <Bird> or <BirdsAmount>)")
    if r.camera is None:
        r.camera = Camera(*(LEGACY_CAMERA if legacy else DEFAULT_CAMERA))
        repairs.append(f"no <Camera>: using x={r.camera.x:g} y={r.camera.y:g} minWidth={r.camera.min_width:g} "
                       f"maxWidth={r.camera.max_width:g}")
    if r.slingshot is None:
        r.slingshot = Slingshot(*(LEGACY_SLINGSHOT if legacy else DEFAULT_SLINGSHOT))
        repairs.append(f"no <Slingshot>: using x={r.slingshot.x:g} y={r.slingshot.y:g}")
    objects = [o for v in r.objects.values() for o in v]
    if not width_given:
        width = _width_for(objects, r.slingshot, width)
        if width > 1:
            repairs.append(f"no width given and objects reach beyond the 1-tile world: using width {width}")
    _lift_sunken(r.objects, repairs)
    if not r.objects["pig"]:
        r.warnings.append("the level has no pigs: it is won once the first shot has settled")
    name = Path(source).stem if source and not source.startswith("<") else "level"
    return Level(name=name, path=source, width=width, camera=r.camera, birds=r.birds, slingshot=r.slingshot,
                 blocks=r.objects["block"], pigs=r.objects["pig"], tnts=r.objects["tnt"],
                 platforms=r.objects["platform"], repairs=repairs, warnings=r.warnings,
                 high_score=r.high_score, scenario_id=r.scenario_id,
                 schema="legacy" if legacy else "fork" if r.fork_elements else "classic")


def _width_for(objects: list[LevelObject], sling: Slingshot, width: int) -> int:
    reach = max([abs(sling.x)] + [abs(o.x) + o.extent()[0] for o in objects])
    while reach > width * catalog.TILE_WIDTH / 2 and width < MAX_WIDTH:
        width += 1
    return width


def _lift_sunken(objects: dict[str, list[LevelObject]], repairs: list[str]) -> None:
    for kind in ("block", "pig", "tnt"):
        for i, o in enumerate(objects[kind]):
            bottom = o.y - o.extent()[1]
            if bottom < catalog.GROUND_Y - GROUND_TOLERANCE:
                lifted = catalog.GROUND_Y - bottom
                objects[kind][i] = replace(o, y=o.y + lifted)
                repairs.append(f"line {o.line}: {o.kind} {o.type} at y={o.y:g} is {lifted:.2f} below the "
                               "ground; lifted onto it")
