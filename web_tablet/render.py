"""A Pillow picture of the tablet screen: sky, ground, slingshot, platforms, blocks coloured by material
with cracks by damage, TNT, pigs, birds (waiting, ready, flying), the last trajectory, score and birds."""
from __future__ import annotations

import io
import zlib
from pathlib import Path

from PIL import Image, ImageDraw, ImageFont

from web_tablet import catalog
from web_tablet.game import Drawable, Game
from web_tablet.screen import SCREEN_H, SCREEN_W, Screen

SKY_TOP, SKY_BOTTOM = (120, 190, 245), (210, 236, 250)
GROUND, GRASS = (118, 86, 52), (96, 170, 60)
PLATFORM = (88, 96, 84)
PIG, PIG_DARK = (120, 200, 70), (60, 120, 40)
TNT, WOOD_DARK = (200, 40, 30), (90, 60, 30)
TEXT = (20, 24, 40)


def _font(size: int):
    try:
        return ImageFont.truetype("DejaVuSans-Bold.ttf", size)
    except OSError:
        return ImageFont.load_default()


CLOUDS = ((150, 140, 1.0), (430, 100, 0.7), (690, 190, 1.1), (900, 130, 0.8))   # x px, y px, size


def _sky() -> Image.Image:
    grad = Image.new("RGB", (1, SCREEN_H))
    for y in range(SCREEN_H):
        f = y / (SCREEN_H - 1)
        grad.putpixel((0, y), tuple(round(a + (b - a) * f) for a, b in zip(SKY_TOP, SKY_BOTTOM)))
    sky = grad.resize((SCREEN_W, SCREEN_H))
    d = ImageDraw.Draw(sky)
    for cx, cy, k in CLOUDS:
        for dx, dy, r in ((-40, 8, 26), (-10, -8, 34), (28, 4, 28), (55, 12, 20)):
            d.ellipse([cx + k * (dx - r), cy + k * (dy - r), cx + k * (dx + r), cy + k * (dy + r)],
                      fill=(250, 252, 255))
    return sky


_SKY: Image.Image | None = None


def render_image(game: Game, screen: Screen | None = None) -> Image.Image:
    global _SKY
    screen = screen or Screen.from_level(game.level)
    if _SKY is None:
        _SKY = _sky()
    img = _SKY.copy()
    d = ImageDraw.Draw(img)
    ground_px = screen.world_to_px((0.0, catalog.GROUND_Y))[1]
    d.rectangle([0, ground_px, SCREEN_W, SCREEN_H], fill=GROUND)
    d.rectangle([0, ground_px, SCREEN_W, ground_px + 6], fill=GRASS)
    for x in (-game.level.half_width, game.level.half_width):   # the world's edges
        px = screen.world_to_px((x, 0.0))[0]
        if 0 <= px <= SCREEN_W:
            d.line([px, 0, px, ground_px], fill=(255, 255, 255), width=1)
    trajectory = game.trajectory
    for i, p in enumerate(trajectory):
        if i % 3 == 0:
            x, y = screen.world_to_px(p)
            d.ellipse([x - 2, y - 2, x + 2, y + 2], fill=(255, 255, 255))
    drawables = game.drawables()
    order = {"platform": 0, "slingshot": 1, "block": 2, "tnt": 2, "pig": 3, "egg": 4, "bird": 5}
    for dr in sorted(drawables, key=lambda q: order.get(q.kind, 9)):
        _draw(d, screen, dr)
    _hud(d, game)
    return img


def _draw(d: ImageDraw.ImageDraw, screen: Screen, dr: Drawable) -> None:
    if dr.kind == "slingshot":
        _slingshot(d, screen, dr)
        return
    if dr.kind == "platform":
        d.polygon([screen.world_to_px(v) for v in dr.polygon], fill=PLATFORM, outline=(50, 56, 48))
        return
    if dr.kind == "block":
        color = catalog.MATERIALS[dr.material].color
        outline = tuple(int(c * 0.55) for c in color)
        if dr.circle:
            _disc(d, screen, dr.circle, color, outline)
        else:
            d.polygon([screen.world_to_px(v) for v in dr.polygon], fill=color, outline=outline, width=2)
        if catalog.BLOCK_TYPES[dr.type].hollow:
            _hole(d, screen, dr)
        _cracks(d, screen, dr, outline)
    elif dr.kind == "tnt":
        pts = [screen.world_to_px(v) for v in dr.polygon]
        d.polygon(pts, fill=TNT, outline=(90, 10, 10), width=2)
        cx, cy = screen.world_to_px((dr.x, dr.y))
        d.text((cx, cy), "TNT", fill=(255, 230, 120), anchor="mm", font=_font(max(8, int(screen.scale * 0.22))))
    elif dr.kind == "pig":
        _disc(d, screen, dr.circle, PIG, PIG_DARK)
        _pig_face(d, screen, dr)
        _cracks(d, screen, dr, PIG_DARK)
    elif dr.kind in ("bird", "egg"):
        color = (250, 250, 235) if dr.kind == "egg" else catalog.BIRD_TYPES[dr.type].color
        _disc(d, screen, dr.circle, color, (30, 30, 30))
        if dr.kind == "bird":
            cx, cy = screen.world_to_px((dr.circle[0], dr.circle[1]))
            r = dr.circle[2] * screen.scale
            d.ellipse([cx + r * 0.1, cy - r * 0.45, cx + r * 0.5, cy - r * 0.05], fill=(255, 255, 255))
            d.polygon([(cx + r * 0.6, cy), (cx + r * 1.2, cy + r * 0.15), (cx + r * 0.6, cy + r * 0.35)],
                      fill=(245, 170, 30))


def _disc(d, screen, circle, fill, outline) -> None:
    cx, cy = screen.world_to_px((circle[0], circle[1]))
    r = circle[2] * screen.scale
    d.ellipse([cx - r, cy - r, cx + r, cy + r], fill=fill, outline=outline, width=2)


def _hole(d, screen, dr: Drawable) -> None:
    cx, cy = screen.world_to_px((dr.x, dr.y))
    r = catalog.BLOCK_TYPES[dr.type].w * 0.2 * screen.scale
    d.ellipse([cx - r, cy - r, cx + r, cy + r], fill=(60, 60, 70))


def _cracks(d, screen, dr: Drawable, color) -> None:
    """More cracks the lower the health; the pattern is fixed per object id."""
    n = int((1.0 - dr.health) * 5 + 0.5) if dr.health < 0.95 else 0
    if n == 0:
        return
    seed = zlib.crc32(dr.id.encode())
    cx, cy = screen.world_to_px((dr.x, dr.y))
    size = (max(abs(v[0] - dr.x) for v in dr.polygon) if dr.polygon else dr.circle[2]) * screen.scale
    for k in range(n):
        seed = (seed * 1103515245 + 12345) & 0x7FFFFFFF
        ax, ay = ((seed >> 4) % 100 - 50) / 100 * size, ((seed >> 12) % 100 - 50) / 100 * size * 0.5
        bx, by = ax * 0.2 + ((seed >> 20) % 40 - 20) / 100 * size, ay * 0.2
        d.line([cx + ax, cy + ay, cx + bx, cy + by, cx + bx * 0.5 - ay * 0.3, cy + by + ax * 0.2],
               fill=color, width=2)


def _pig_face(d, screen, dr: Drawable) -> None:
    cx, cy = screen.world_to_px((dr.x, dr.y))
    r = dr.circle[2] * screen.scale
    d.ellipse([cx - r * 0.35, cy - r * 0.05, cx + r * 0.35, cy + r * 0.45], fill=(150, 220, 100),
              outline=PIG_DARK)
    for sx in (-0.12, 0.12):
        d.ellipse([cx + sx * r - r * 0.06, cy + r * 0.12, cx + sx * r + r * 0.06, cy + r * 0.28], fill=PIG_DARK)
    for sx in (-0.42, 0.42):
        d.ellipse([cx + sx * r - r * 0.16, cy - r * 0.5, cx + sx * r + r * 0.16, cy - r * 0.18], fill=(255, 255, 255))
        d.ellipse([cx + sx * r - r * 0.06, cy - r * 0.4, cx + sx * r + r * 0.06, cy - r * 0.28], fill=(0, 0, 0))


def _slingshot(d, screen, dr: Drawable) -> None:
    base = screen.world_to_px((dr.x, catalog.GROUND_Y))
    fork = screen.world_to_px((dr.x, dr.y + 0.45))
    s = screen.scale
    d.line([base, fork], fill=WOOD_DARK, width=max(3, int(0.14 * s)))
    for side in (-1, 1):
        tip = screen.world_to_px((dr.x + side * 0.28, dr.y + 1.05))
        d.line([fork, tip], fill=WOOD_DARK, width=max(3, int(0.12 * s)))


def _hud(d, game: Game) -> None:
    font = _font(26)
    d.text((SCREEN_W - 20, 16), f"Score {game.score}", fill=TEXT, anchor="ra", font=font)
    d.text((20, 16), f"Birds {game.birds_left}", fill=TEXT, font=font)
    small = _font(18)
    d.text((20, 50), f"{game.level.name}   shot {game.attempt}", fill=TEXT, font=small)
    if game.phase in ("won", "lost"):
        banner = "Level cleared!" if game.phase == "won" else "Level failed"
        d.text((SCREEN_W / 2, SCREEN_H / 3), banner, fill=(255, 255, 255), anchor="mm", font=_font(56),
               stroke_width=3, stroke_fill=TEXT)


def render_png(game: Game, path=None, screen: Screen | None = None) -> bytes:
    """The tablet screen as PNG bytes; also written to `path` when given."""
    buf = io.BytesIO()
    render_image(game, screen).save(buf, format="PNG", optimize=False, compress_level=3)
    data = buf.getvalue()
    if path is not None:
        Path(path).write_bytes(data)
    return data
