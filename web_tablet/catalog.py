"""What the game is made of: block types and their shapes, materials, pigs, birds, TNT, platforms, and the
world constants, each with the Science Birds version its value comes from (the choices are argued in
`web_tablet.game`). Every other module reads these tables; none repeats a number.

Tags: SB-orig = lucasnfe/science-birds, SB-ANU = the ANU novelty fork, SB-PhyQ = the Phy-Q benchmark fork.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

# --- world (all versions) -------------------------------------------------------------------------
GRAVITY = 9.81
GRAVITY_SCALE = 0.48          # the bird's _launchGravity (all versions) and SB-PhyQ's block gravity scale
G = GRAVITY * GRAVITY_SCALE   # 4.7088 units/s^2 for every body, see game docstring
DT = 0.02                     # Unity fixed time step
GROUND_Y = -3.5               # top of the Landscape ground collider
TILE_WIDTH = 17.5             # world units per Level@width tile
LEVEL_HEIGHT = 11.58
GROUND_FRICTION = 0.4         # Unity default material

# --- launch (all versions) ------------------------------------------------------------------------
MAX_LAUNCH_SPEED = 10.0       # units/s at full pull
DRAG_RADIUS = 1.0             # the pull is clamped to this circle around the anchor (units)
ANCHOR_OFFSET = (-0.15, 0.8)  # anchor = slingshot - SLING_SELECT_POS (0.15, -0.8)

# --- damage (SB-PhyQ) -----------------------------------------------------------------------------
DAMAGE_SCALE = 11.22          # damage per unit of momentum (bird hits); other hits use half of it
OBJECT_HIT_FACTOR = 0.5

# --- scoring (SB-ANU / SB-PhyQ, the AIBIRDS builds) -----------------------------------------------
PIG_POINTS = 5000
BLOCK_POINTS = 500
UNUSED_BIRD_POINTS = 10000
MIN_DAMAGE_POINTS = 10        # a bird hit scores 10 x round(damage) only above this


@dataclass(frozen=True)
class Material:
    name: str
    friction: float     # Unity/Box2D friction (mixed as sqrt(f1 f2))
    bounciness: float
    density: float
    defence: float      # damage subtracted from every hit
    color: tuple[int, int, int]


MATERIALS: dict[str, Material] = {
    # friction SB-orig (4 / 4 / 0.74), bounciness, density and defence SB-PhyQ
    "wood": Material("wood", 4.0, 0.0, 1.5, 2.5, (196, 140, 72)),
    "stone": Material("stone", 4.0, 0.1, 4.0, 15.0, (142, 146, 152)),
    "ice": Material("ice", 0.74, 0.2, 0.75, 2.0, (150, 214, 240)),
}


@dataclass(frozen=True)
class BlockType:
    """A block's collider: 'box' (w x h), 'circle' (diameter w) or 'triangle' (right angle bottom left)."""
    name: str
    shape: str
    w: float
    h: float
    hp: tuple[float, float, float]   # wood, stone, ice (SB-PhyQ)
    hollow: bool = False             # drawn with a hole; the collider is solid as in SB-orig

    def hp_for(self, material: str) -> float:
        return self.hp[("wood", "stone", "ice").index(material)]


# Sizes: SB-orig prefabs (= the IratusAves generator table most level files were written with).
BLOCK_TYPES: dict[str, BlockType] = {b.name: b for b in (
    BlockType("SquareHole", "box", 0.84, 0.84, (120, 160, 70), hollow=True),
    BlockType("RectFat", "box", 0.85, 0.43, (80, 140, 53)),
    BlockType("RectSmall", "box", 0.85, 0.22, (50, 80, 33)),
    BlockType("RectTiny", "box", 0.43, 0.22, (40, 60, 26)),
    BlockType("RectMedium", "box", 1.68, 0.22, (70, 120, 47)),
    BlockType("RectBig", "box", 2.06, 0.22, (100, 140, 65)),
    BlockType("SquareSmall", "box", 0.43, 0.43, (60, 100, 40)),
    BlockType("SquareTiny", "box", 0.22, 0.21, (20, 30, 13)),
    BlockType("Circle", "circle", 0.76, 0.76, (200, 600, 125)),
    BlockType("CircleSmall", "circle", 0.41, 0.41, (150, 300, 100)),
    BlockType("Triangle", "triangle", 0.82, 0.82, (80, 140, 53)),
    BlockType("TriangleHole", "triangle", 0.84, 0.84, (70, 140, 48), hollow=True),
)}


@dataclass(frozen=True)
class PigType:
    name: str
    radius: float       # SB-orig polygon size / 2, as a circle
    hp: float           # SB-PhyQ
    density: float = 2.0
    defence: float = 1.0
    friction: float = 0.7
    bounciness: float = 0.05


PIG_TYPES: dict[str, PigType] = {p.name: p for p in (
    PigType("BasicSmall", 0.235, 1.0),
    PigType("BasicMedium", 0.39, 15.0),
    PigType("BasicBig", 0.495, 80.0),
)}
PIG_ALIASES = {"BasicLarge": "BasicBig"}   # SB-ANU's enum name for the BasicBig prefab


@dataclass(frozen=True)
class BirdType:
    name: str
    radius: float                       # SB-PhyQ circle collider
    density: float
    multipliers: tuple[float, float, float]   # damage on wood, stone, ice
    bounciness: float                   # SB-ANU
    color: tuple[int, int, int]

    @property
    def mass(self) -> float:
        return self.density * math.pi * self.radius ** 2

    def multiplier(self, material: str) -> float:
        return self.multipliers[("wood", "stone", "ice").index(material)]


BIRD_TYPES: dict[str, BirdType] = {b.name: b for b in (
    BirdType("BirdRed", 0.17, 6.0, (1.0, 1.0, 1.0), 0.3, (214, 40, 40)),
    BirdType("BirdBlue", 0.18, 4.5, (1.0, 1.0, 4.0), 0.174, (70, 140, 230)),
    BirdType("BirdYellow", 0.16, 6.0, (2.4, 1.0, 1.2), 0.16, (250, 210, 40)),
    BirdType("BirdBlack", 0.20, 6.0, (1.0, 2.5, 1.0), 0.021, (40, 40, 44)),
    BirdType("BirdWhite", 0.26, 4.0, (0.8, 1.0, 0.8), 0.16, (245, 245, 240)),
)}
BIRD_FRICTION = 0.6

# Special powers (given on tap).
BLUE_SPLIT_DEGREES = (10.0, 0.0, -10.0)   # three birds at the same speed
YELLOW_IMPULSE = 4.0                      # along the velocity
WHITE_EGG_IMPULSE = 6.0                   # egg down; the bird itself is thrown up
WHITE_SELF_IMPULSE = 10.0
EGG_RADIUS = 0.12


@dataclass(frozen=True)
class Blast:
    radius: float
    power: float    # impulse at the centre, falling linearly to 0 at the radius
    damage: float   # damage at the centre, falling linearly to 0 at the radius


TNT_SIZE = 0.66          # SB-orig box
TNT_HP = 3.0             # SB-ANU / SB-PhyQ
TNT_DEFENCE = 2.0
TNT_MASS = 1.0           # SB-orig
TNT_BLAST = Blast(2.5, 4.0, 100.0)            # SB-PhyQ
BLACK_BLAST = Blast(3.0, 4.0, 100.0)          # radius/power SB-PhyQ, damage that of TNT (see game)
EGG_BLAST = Blast(2.0, 3.0, 60.0)

PLATFORM_SIZE = 0.64     # box scaled by scaleX / scaleY, static


def object_extent(kind: str, type_: str, scale_x: float = 1.0, scale_y: float = 1.0) -> tuple[float, float]:
    """Unrotated width and height of an object's collider (units)."""
    if kind == "block":
        bt = BLOCK_TYPES[type_]
        return bt.w, bt.h
    if kind == "pig":
        r = PIG_TYPES[type_].radius
        return 2 * r, 2 * r
    if kind == "tnt":
        return TNT_SIZE, TNT_SIZE
    if kind == "platform":
        return PLATFORM_SIZE * scale_x, PLATFORM_SIZE * scale_y
    raise ValueError(f"unknown object kind {kind!r}")


def triangle_vertices(w: float, h: float) -> list[tuple[float, float]]:
    """Right triangle in its bounding box, centred on the box (the prefab's pivot), right angle at the
    bottom left as in the SB-orig Triangle prefab's collider path."""
    return [(-w / 2, -h / 2), (w / 2, -h / 2), (-w / 2, h / 2)]
