"""The control panel and its tabs: Play (mode, level, Darwin's turn, settings, the conversation and the
UDP link) and Learner (strategy, k, reuse, the case library as a table, plots of the learned weights
(the paper's Fig. 7), of the last retrieval (Fig. 8) and of the library's growth and Darwin's scores)
are built here; the Spec tab (app.panel_spec) and the Library tab (app.panel_library) are composed
from their modules, which set their widgets on the `Panel`. This module owns the `Panel`, input
checking of its widgets, `refresh()` (run from the loop when `session.revision` moved on) and the plots,
drawn with matplotlib on the session's slow lane only when their data changed, so the 30 Hz loop never
waits for them; it must not edit the spec or library files itself (the tab modules do).
"""
from __future__ import annotations

import html
import io
import math
import re
import threading

import numpy as np
import viser
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from PIL import Image

from app import input_guard as check
from app import panel_library, panel_spec
from app.input_guard import InputGuard
from app.page_files import PageFiles
from app.panel_confirm import MAX_PATH_CHARS, Confirm  # noqa: F401 (importable from here as before)
from app.panel_spec import MAX_SPEC_BYTES, SPEC_EDITOR_CSS  # noqa: F401 (as before)
from app.session import MODE_LABELS, MODES, Session

CASE_ROWS = 25
K_MAX = 20             # the most cases a retrieval may combine, as the page offers it
LINK_COUNTERS = ("sent", "received", "foreign", "unsigned", "malformed", "oversized", "rejected")
PLOT_SIZE = (4.2, 2.6)


class Panel:
    def __init__(self, server: viser.ViserServer, session: Session, on_tablet_view, files: PageFiles):
        """`files`: the folders whose files the panel may load, save, open or export, and how their
        paths are shown."""
        self.server = server
        self.session = session
        self.files = files
        self.guard = InputGuard(server, self._refused)
        self._seen_revision = -1
        self._plot_key = None
        self._plot_lock = threading.Lock()
        gui = server.gui
        gui.configure_theme(control_width="large", dark_mode=False)
        self.status = gui.add_markdown("")
        tabs = gui.add_tab_group()
        with tabs.add_tab("Play"):
            self._play_tab(gui, on_tablet_view)
        with tabs.add_tab("Learner"):
            self._learner_tab(gui)
        with tabs.add_tab("Spec"):
            self._spec_tab(gui)
        with tabs.add_tab("Library"):
            self._library_tab(gui)
        self.refresh()

    # ---- tabs ---------------------------------------------------------------------------------
    def _play_tab(self, gui, on_tablet_view) -> None:
        s = self.session
        labels = tuple(MODE_LABELS[m] for m in MODES)
        self.mode = self._input(gui.add_dropdown("Mode", labels, initial_value=MODE_LABELS[s.mode]),
                                check.choice(labels), "mode")
        self.mode.on_update(self._safely("mode", lambda: s.set_mode(MODES[labels.index(self.mode.value)])))
        self.level = self._input(gui.add_dropdown("Level", self._level_names(),
                                                  initial_value=self._level_names()[s.level_index]),
                                 check.choice(self._level_names), "level")
        self.level.on_update(self._safely("level", self._choose_level))
        gui.add_button("Restart level").on_click(lambda e: s.restart_level())
        gui.add_button("Next level").on_click(lambda e: s.next_level())
        gui.add_button("Darwin, your turn").on_click(lambda e: s.start_darwin_turn())
        gui.add_button("Tablet view").on_click(lambda e: on_tablet_view(e.client))
        gui.add_button("Teacher view").on_click(lambda e: on_tablet_view(e.client, teacher=True))
        self.conversation = gui.add_markdown("")
        self.link = gui.add_markdown("", visible=False)
        # folded away by default: the Play tab stays short, so Darwin stays in view below the panel
        with gui.add_folder("Darwin's settings", expand_by_default=False):
            self.turn_after = self._input(gui.add_checkbox("Darwin plays after each demonstration",
                                                           s.settings.turn_after_demo), check.flag)
            self.turn_after.on_update(lambda e: setattr(s.settings, "turn_after_demo", self.turn_after.value))
            self.ask_help = self._input(gui.add_checkbox("Ask for help when unsure", s.settings.ask_for_help),
                                        check.flag)
            self.ask_help.on_update(lambda e: setattr(s.settings, "ask_for_help", self.ask_help.value))
            self.help_threshold = self._input(gui.add_slider("Unsure above predicted error", 0.0, 1.0, 0.01,
                                                             s.settings.help_threshold),
                                              check.number(0.0, 1.0), "help threshold")
            self.help_threshold.on_update(
                lambda e: setattr(s.settings, "help_threshold", self.help_threshold.value))

    def _learner_tab(self, gui) -> None:
        from learner.spec import REUSE_METHODS, STRATEGIES

        s = self.session
        self.strategy = self._input(gui.add_dropdown("Strategy", STRATEGIES, initial_value=s.learner.strategy,
                                                     hint="adaptive = Robot A, knn = Robot B, random = Robot C"),
                                    check.choice(STRATEGIES), "strategy")
        self.strategy.on_update(self._safely("strategy", lambda: s.set_learner(strategy=self.strategy.value)))
        self.k = self._input(gui.add_number("k", s.learner.k, min=1, max=K_MAX, step=1), check.whole(1, K_MAX), "k")
        self.k.on_update(self._safely("k", lambda: s.set_learner(k=self.k.value)))
        self.reuse = self._input(gui.add_dropdown("Reuse", REUSE_METHODS, initial_value=s.learner.spec.reuse),
                                 check.choice(REUSE_METHODS), "reuse")
        self.reuse.on_update(lambda e: self._set_reuse(self.reuse.value))
        self.weights_plot = gui.add_image(_blank(), label="Learned weights (Fig. 7)", format="png")
        self.retrieval_plot = gui.add_image(_blank(), label="Last retrieval (Fig. 8)", format="png")
        self.growth_plot = gui.add_image(_blank(), label="Library and Darwin's scores", format="png")
        self.cases = gui.add_html("")

    def _spec_tab(self, gui) -> None:
        panel_spec.build(self, gui)

    def _library_tab(self, gui) -> None:
        panel_library.build(self, gui)

    # ---- actions ------------------------------------------------------------------------------
    def _input(self, handle, validate, what: str | None = None):
        """`handle`, whose every value from a page is checked with `validate` first (app.input_guard)."""
        return self.guard.expect(handle, validate, what)

    def _refused(self, what: str, message: str) -> None:
        self.session.last_error = f"{what}: refused {message}"
        self.session.revision += 1

    def _safely(self, what: str, action):
        """A GUI callback whose bad input (a browser can send any value) is shown, not raised."""
        def callback(_event) -> None:
            try:
                action()
            except ValueError as e:
                self.session.last_error = f"{what}: {e}"
                self.session.revision += 1
        return callback

    def _level_names(self) -> tuple[str, ...]:
        return tuple(f"{i + 1}. {p.stem}" for i, p in enumerate(self.session.levels))

    def _choose_level(self) -> None:
        index = self._level_names().index(self.level.value)
        if index != self.session.level_index:
            self.session.load_level(index)

    def _set_reuse(self, method: str) -> None:
        text = re.sub(r'(<reuse\s+method=")[^"]*(")', lambda m: m.group(1) + method + m.group(2),
                      self.session.spec_text, count=1)
        if text != self.session.spec_text:
            self.spec_text.value = text
            panel_spec.apply(self)

    def show_link(self, counters: dict) -> None:
        """The UDP link's counters (app.udp.LinkCounters.snapshot)."""
        shown = ", ".join(f"{name} {counters[name]}" for name in LINK_COUNTERS)
        last = counters.get("last_error")
        self.link.content = f"**UDP link**: {shown}" + (
            f"\n\n<span style='color:#666'>last refused: {html.escape(last)}</span>" if last else "")
        self.link.visible = True

    # ---- refresh ------------------------------------------------------------------------------
    def refresh(self) -> None:
        """Bring the panel up to date with the session. Cheap when nothing changed; whatever reads the
        library or draws a plot runs on the session's slow lane, never in the 30 Hz loop."""
        s = self.session
        if s.revision == self._seen_revision:
            return
        self._seen_revision = s.revision
        with s.lock:
            convo = list(s.history.conversation[-8:])
            status = s.status()
            busy, error = s.busy, s.last_error
        shown = self.files.redact   # messages may name files: never the server's absolute paths
        self.status.content = f"**{html.escape(status)}**" + (f" - {busy}" if busy else "") + (
            f"\n\n<span style='color:#b00'>{html.escape(shown(error))}</span>" if error else "")
        # a box of fixed height (it scrolls): the panel keeps its size, and Darwin in the 3D view below
        # it stays in view however long the conversation
        lines = "<br>".join(conversation_line(who, shown(text)) for _, who, text in convo[::-1]) or (
            "<i>Nothing said yet.</i>")
        self.conversation.content = ("**Conversation** (newest first)\n\n<div style='max-height:5.8em;"
                                     f"overflow-y:auto;font-size:0.85em;line-height:1.45'>{lines}</div>")
        if self.level.options != self._level_names():
            self.level.options = self._level_names()
        if self.level.value != self._level_names()[s.level_index]:
            self.level.value = self._level_names()[s.level_index]
        report = html.escape(shown(s.library_report))
        if self.library_status.content != report:
            self.library_status.content = report
        self._refresh_library()

    def _refresh_library(self) -> None:
        s = self.session
        weights = dict(s.learner.weights)
        retrieval, retrieval_all = s.last_retrieval, dict(s.last_all_distances)
        growth = (list(s.history.library_size), list(s.history.darwin_scores))
        key = (s.library_revision, tuple(sorted(weights.items())), id(retrieval), len(growth[0]), len(growth[1]))
        if key == self._plot_key:
            return
        self._plot_key = key
        learner = s.learner

        def read_and_draw():
            lib = learner.library
            cases = lib.cases("demonstration")
            scores = {c.id: c.outcome.log_score for c in cases if c.outcome is not None}
            info = (f"`{html.escape(self.files.shown(lib.path))}`: **{len(cases)}** demonstrations, "
                    f"**{lib.count('trial')}** trials")
            with self._plot_lock:
                images = (weights_png(weights), retrieval_png(retrieval, retrieval_all, scores), growth_png(*growth))
            return info, cases_table(cases[-CASE_ROWS:][::-1], learner.spec), images

        def done(result, error, finished):
            if error is None:
                info, table, images = result
                self.library_info.content, self.cases.content = info, table
                self.weights_plot.image, self.retrieval_plot.image, self.growth_plot.image = images

        s.worker.submit(read_and_draw, done, lane="slow")


def conversation_line(who: str, text: str) -> str:
    """One line of the conversation: what someone said in bold-named speech; what the tablet or the
    learner reports (shots, spec and library actions) in grey italics."""
    if who in ("tablet", "learner"):
        return f"<span style='color:#666'><i>{html.escape(text)}</i></span>"
    return f"<b>{html.escape(who)}:</b> {html.escape(text)}"


def cases_table(cases, spec) -> str:
    """The latest cases as an HTML table: problem features, solution, outcome, source."""
    if not cases:
        return "<p><i>No cases yet: play a shot on the tablet.</i></p>"
    prob = [f.name for f in spec.problem if f.type in ("int", "float", "bool", "string")][:4]
    sol = [f.name for f in spec.solution]
    head = "".join(f"<th>{html.escape(h)}</th>" for h in ["#", *prob, *sol, "gained", "source"])
    rows = []
    for c in cases:
        cells = [str(c.id)] + [_fmt(c.problem.get(n)) for n in prob] + [_fmt(c.solution.get(n)) for n in sol]
        cells.append("-" if c.outcome is None else f"{c.outcome.score:.0f}")
        cells.append(html.escape(str(getattr(c.provenance, "source", ""))))
        rows.append("<tr>" + "".join(f"<td>{x}</td>" for x in cells) + "</tr>")
    return ("<table style='font-size:11px;border-collapse:collapse;width:100%'><tr>" + head + "</tr>"
            + "".join(rows) + "</table>")


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.0f}" if abs(v) >= 100 else f"{v:.3g}"
    return html.escape(str(v)) if v is not None else "-"


def _blank() -> np.ndarray:
    return np.full((20, 20, 3), 255, np.uint8)


def _png(fig: Figure) -> np.ndarray:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    buf.seek(0)
    return np.asarray(Image.open(buf).convert("RGB"))


def weights_png(weights: dict) -> np.ndarray:
    fig = Figure(figsize=PLOT_SIZE)
    ax = fig.add_subplot()
    names = list(weights)
    ax.bar(range(len(names)), [weights[n] for n in names], color="#4a7bd0")
    ax.set_xticks(range(len(names)), names, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("weight")
    ax.set_title("Learned feature weights", fontsize=9)
    return _png(fig)


def retrieval_png(retrieval, retrieval_all: dict, case_scores: dict[int, float]) -> np.ndarray:
    """Distance from the query to every case against its log score; the retrieved ones as red crosses."""
    fig = Figure(figsize=PLOT_SIZE)
    ax = fig.add_subplot()
    if retrieval is None or not case_scores:
        ax.text(0.5, 0.5, "no retrieval yet", ha="center", va="center")
    else:
        all_d = retrieval_all
        if all_d:
            ids = [i for i in all_d if i in case_scores]
            ax.scatter([all_d[i] for i in ids], [case_scores[i] for i in ids], s=12, c="#888", label="cases")
        got = [(d, case_scores[int(i)]) for i, d in zip(retrieval.case_ids, retrieval.distances)
               if int(i) in case_scores]
        if got:
            ax.scatter(*zip(*got), marker="x", c="red", s=50, label="retrieved", zorder=3)
        # the legend above the plot, where it covers no case (a case at distance 0 is the usual one)
        ax.legend(fontsize=7, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=2, frameon=False,
                  borderaxespad=0.2)
        _log_score_axis(ax, case_scores.values())
        shown = [*all_d.values(), *map(float, retrieval.distances)]
        far = max([1e-6, *shown])
        ax.set_xlim(-0.04 * far, far * 1.08)   # a case at the query itself is drawn off the axis line
    ax.set_xlabel("distance to query")
    ax.set_ylabel("log10(1 + score)")
    ax.set_title("Last retrieval", fontsize=9, loc="left")
    return _png(fig)


def growth_png(library_size: list, darwin_scores: list) -> np.ndarray:
    """Cases in the library over session time; Darwin's log score per attempt."""
    fig = Figure(figsize=(PLOT_SIZE[0], PLOT_SIZE[1] * 1.5))
    top, bottom = fig.subplots(2, 1)
    if library_size:
        times = [t / 60.0 for t, _ in library_size]
        top.step(times, [n for _, n in library_size], where="post", color="#4a7bd0")
    top.yaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))
    top.set_ylim(bottom=0)
    top.set_xlabel("session time (min)", fontsize=8)
    top.set_ylabel("cases", fontsize=8)
    top.set_title("Case library", fontsize=9)
    if darwin_scores:
        logs = [math.log10(1 + max(0, v)) for _, v in darwin_scores]
        bottom.plot([a for a, _ in darwin_scores], logs, "o-", color="#d04a4a")
        bottom.set_xlim(0.5, max(len(darwin_scores), 1) + 0.5)
        _log_score_axis(bottom, logs)
    bottom.xaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))
    bottom.set_xlabel("Darwin's attempt", fontsize=8)
    bottom.set_ylabel("log10(1 + score)", fontsize=8)
    bottom.set_title("Darwin's score per attempt", fontsize=9)
    fig.tight_layout()
    return _png(fig)


def _log_score_axis(ax, log_scores) -> None:
    """A log-score axis from 0 (no score) to a little over the best, at least to 1: a row of zeros is
    drawn on the floor, not in the middle of a +-0.04 range."""
    top = max([1.0, *log_scores])
    ax.set_ylim(-0.05 * top, top * 1.1)
