"""The teacher's page around the 3D scene. On a 1280 x 800 window one camera cannot show the game large
enough to aim (a bird of 15 of the tablet's 1024 pixels) and Darwin's head and arm beside it, so the
page is split: the game window (the tablet device page, app.tablet_page, embedded) at the bottom left,
the control panel at the top right, and the 3D view framing Darwin at the tablet into the corner they
leave free (`DARWIN_REGION`, used by app.scene's teacher camera). The orbit stays, gentler than
viser's default."""
from __future__ import annotations

import html

from web_tablet.screen import SCREEN_H, SCREEN_W

GAME_WINDOW_WIDTH = 720      # CSS px: the bird >= 10 px and a full pull >= 75 px on every bundled level
STRIP_PX = 36                # the tablet page's status strip when embedded
WINDOW_MARGIN_PX = 12
# where Darwin is framed in the view, as fractions (x0, y0, x1, y1; y down): right of the game window,
# under the control panel of a 1280 x 800 window (a larger window leaves more room around it)
DARWIN_REGION = (0.61, 0.66, 0.99, 0.99)
# viser has no setting for the orbit's speed; its camera controls are reachable from a frame of the
# page's own origin (a srcdoc frame), which slows rotating and zooming down
ORBIT = {"azimuthRotateSpeed": 0.4, "polarRotateSpeed": 0.4, "dollySpeed": 0.15, "truckSpeed": 1.0}


def _srcdoc_frame(script: str, style: str, title: str) -> str:
    return (f'<iframe title="{title}" srcdoc="{html.escape(f"<script>{script}</script>")}" '
            f'style="{style}"></iframe>')


def add_game_window(gui, tablet_port: int, width: float = GAME_WINDOW_WIDTH):
    """The tablet page as a floating window of the teacher's page, at the bottom left (`gui`: one
    browser's, so each can fold its window away). Its frame finds the page on the host the browser
    used for the teacher's page, with the same query (a token, say)."""
    height = width * SCREEN_H / SCREEN_W + STRIP_PX
    go = ("var p=parent.location;location.replace(p.protocol+'//'+p.hostname+':"
          f"{int(tablet_port)}/?embed'+p.search.replace('?','&'));")
    sets = "".join(f"if(c.{k}!=={v})c.{k}={v};" for k, v in ORBIT.items())
    orbit = f"setInterval(function(){{var m=parent.__viserMutable,c=m&&m.cameraControl;if(c){{{sets}}}}},1000);"
    window = gui.add_panel()
    with window.add_tab("Tablet"):
        gui.add_html(
            _srcdoc_frame(go, f"display:block;width:{width:.0f}px;height:{height:.0f}px;border:0;"
                              "border-radius:6px", "The tablet")
            + _srcdoc_frame(orbit, "display:none", "orbit"))
    window.float(x=WINDOW_MARGIN_PX, y=-WINDOW_MARGIN_PX, width=width + 2 * WINDOW_MARGIN_PX)
    return window
