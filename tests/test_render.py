"""The tablet screen picture: size, what is where, and that it shows the game's changes."""
from __future__ import annotations

import io

from PIL import Image

from web_tablet import catalog
from web_tablet.game import Game
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths
from web_tablet.render import render_png
from web_tablet.screen import SCREEN_H, SCREEN_W, Screen


def test_png_shows_blocks_in_their_material_colour_and_pigs_green(tmp_path):
    game = Game(load_level(bundled_level_paths()[3]))
    out = tmp_path / "screen.png"
    data = render_png(game, out)
    assert out.read_bytes() == data and data[:8] == b"\x89PNG\r\n\x1a\n"
    img = Image.open(io.BytesIO(data)).convert("RGB")
    assert img.size == (SCREEN_W, SCREEN_H)
    screen = Screen.from_level(game.level)
    for t in game.things("block"):
        if catalog.BLOCK_TYPES[t.type].hollow:
            continue
        x, y = screen.world_to_px(tuple(t.body.position))
        assert img.getpixel((round(x), round(y))) == catalog.MATERIALS[t.material].color, t.id
    pig = game.things("pig")[0]
    px = screen.world_to_px((pig.body.position.x - 0.7 * pig.shape.radius, pig.body.position.y))
    r, g, b = img.getpixel((round(px[0]), round(px[1])))
    assert g > r and g > b
    sky = img.getpixel((SCREEN_W // 2, 100))
    assert sky[2] > sky[0]                     # blue sky at the top
    ground = img.getpixel((SCREEN_W // 2, SCREEN_H - 5))
    assert ground[0] > ground[2]               # brown ground at the bottom


def test_picture_changes_after_a_shot_and_shows_the_banner_when_won():
    game = Game(load_level(bundled_level_paths()[0]))
    before = Image.open(io.BytesIO(render_png(game))).convert("RGB")
    pig = game.things("pig")[0].body.position
    from web_tablet.ballistics import solutions_through
    game.launch(*solutions_through(game, (pig.x, pig.y))[0])
    after = Image.open(io.BytesIO(render_png(game))).convert("RGB")
    screen = Screen.from_level(game.level)
    x, y = screen.world_to_px((pig.x, pig.y))
    assert before.getpixel((round(x), round(y))) != after.getpixel((round(x), round(y)))
    # the white banner text across the upper middle of the screen
    band = [after.getpixel((x, SCREEN_H // 3)) for x in range(300, 724)]
    assert sum(1 for p in band if p == (255, 255, 255)) > 20
