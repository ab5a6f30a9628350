"""What the Learner tab draws and the scene shows, as a researcher reads it: whole attempts and case
counts on the axes, log scores from 0, and no flight path drawn off the screen."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from app import panel
from app.frame import trajectory_px
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths
from web_tablet.screen import SCREEN_H, SCREEN_W
from web_tablet.tablet import Tablet


def _figures(monkeypatch):
    """The figures a plot function draws (it returns only their pixels)."""
    drawn = []
    real = panel._png

    def keep(fig: Figure):
        drawn.append(fig)
        return real(fig)

    monkeypatch.setattr(panel, "_png", keep)
    return drawn


def test_attempts_and_cases_are_whole_numbers_and_scores_start_at_zero(monkeypatch):
    drawn = _figures(monkeypatch)
    image = panel.growth_png([(0.0, 0), (30.0, 1)], [(1, 0.0)])
    assert image.ndim == 3 and image.shape[0] > 100
    top, bottom = drawn[0].axes
    ticks = [t for t in bottom.get_xticks() if bottom.get_xlim()[0] <= t <= bottom.get_xlim()[1]]
    assert ticks == [1.0]
    assert all(float(t).is_integer() for t in top.get_yticks())
    low, high = bottom.get_ylim()
    assert low <= 0.0 < high and high >= 1.0 and abs(low) < 0.1   # a zero score lies on the floor


def test_the_flight_path_is_drawn_only_on_the_screen():
    screen = Tablet(load_level(bundled_level_paths()[0]), 0).screen
    inside = [screen.px_to_world((100.0, 300.0)), screen.px_to_world((900.0, 700.0))]
    outside = [screen.px_to_world((SCREEN_W + 40.0, 700.0)), screen.px_to_world((500.0, SCREEN_H + 5.0))]
    px = trajectory_px(screen, inside + outside)
    assert px.shape == (2, 2) and np.allclose(px, [(100.0, 300.0), (900.0, 700.0)])
    assert trajectory_px(screen, []).shape == (0, 2)


def test_the_conversation_tells_speech_from_reported_events():
    said = panel.conversation_line("Darwin", "I got it! <b>")
    shot = panel.conversation_line("tablet", "Darwin shot at 26 degrees, power 0.85")
    assert said == "<b>Darwin:</b> I got it! &lt;b&gt;"
    assert "<i>Darwin shot at 26 degrees" in shot and "<b>" not in shot
