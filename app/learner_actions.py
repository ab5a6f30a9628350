"""What the panel asks of the learner: switch the retrieval strategy or k, check and apply a feature
spec (every stored case re-encoded under the time budget per packet, then a refit), and the case
library's file actions (new, open, export, download, clear). The long work runs on the learner thread's
slow lane while teaching goes on; a bad request changes nothing and is answered with its errors. It
owns the active spec text and the library epoch (bumped when the library is replaced or cleared); it
must not touch the game, the turn or Darwin's body, nor acquire or revise cases (app.acquisition)."""
from __future__ import annotations

import hashlib
import io
from pathlib import Path

from app import speech

CHECK_SAMPLE = 200              # Check tries a new spec on at most this many stored cases (Apply: all)


def set_learner(s, strategy: str | None = None, k: int | None = None) -> None:
    """Switch the retrieval strategy (adaptive / knn / random: the paper's Robots A, B, C) or k."""
    from learner.spec import STRATEGIES

    if strategy is not None and strategy not in STRATEGIES:
        raise ValueError(f"strategy must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
    if k is not None and not (isinstance(k, int) and k >= 1):
        raise ValueError(f"k must be a whole number >= 1, got {k!r}")

    def done(_, error, finished):
        if error is not None:
            return s._error("settings", error)
        s._publish_mode()

    s.worker.submit(lambda: s.learner.use_strategy(strategy or s.learner.strategy, k),
                  done, lane="slow")


def check_spec(s, text: str) -> list[str]:
    """Every problem of a spec text, as `spec:line:col: message` (empty: it can be applied): its
    XML, schema and XPaths, then its features extracted from the current state packet and from up
    to `CHECK_SAMPLE` stored cases, under the time budget per packet (learner.budget)."""
    from learner.budget import encode_within_budget
    from learner.spec import check_spec, parse_spec

    errors = check_spec(text, source="spec")
    if errors:
        return errors
    samples, _ = spec_samples(s, CHECK_SAMPLE)
    return [str(p) for p in encode_within_budget(text, "spec", samples, parse_spec(text, "spec")).problems]


def spec_samples(s, limit: int | None) -> tuple[list, list[int]]:
    """The packets a new spec is tried on: the current state packet, then the stored cases' (with
    their ids, in the same order)."""
    from learner.budget import Sample

    cases = s.learner.library.packets(limit)
    current = [Sample("the current state packet", problem=s._last_state_xml)] if s._last_state_xml else []
    return current + [Sample(f"case {cid}", p, st) for cid, p, st in cases], [cid for cid, _, _ in cases]


def apply_spec(s, text: str, on_done=None) -> list[str]:
    """Check `text` (its XML, schema and XPaths); if good, return [] and, on the slow lane, encode
    every stored case with it under the time budget per packet, then re-encode the library and
    retrain. Teaching goes on meanwhile: a demonstration committed during it waits for one short
    write at most (`CaseLibrary.reencode`). A bad spec, or one too costly on any packet, changes
    nothing: its errors are returned now, or given to `on_done` as a `SpecError` naming spec:LINE:COL."""
    from learner.budget import encode_within_budget
    from learner.spec import SpecError, check_spec, parse_spec

    errors = check_spec(text, source="spec")
    if errors:
        return errors
    spec = parse_spec(text, source="spec")
    s.busy = "re-encoding the library"
    s.revision += 1
    library = s.learner.library

    def job():
        samples, ids = spec_samples(s, None)
        evaluation = encode_within_budget(text, "spec", samples, spec)
        if not evaluation.ok:
            raise SpecError(evaluation.problems)
        encoded = dict(zip(ids, evaluation.encoded[len(samples) - len(ids):]))
        if s.learner.library is not library:
            raise ValueError("the library was switched meanwhile; apply the spec again")
        s.learner.apply_spec(spec, text, encoded)
        return s.learner.library.count(None)

    def done(n, error, finished):
        s.busy = ""
        if error is not None:
            s._error("apply spec", error)
        else:
            s._spec_text = text
            s.library_revision += 1
            s.publish("/learner/spec", {"xml": text, "sha256": hashlib.sha256(text.encode()).hexdigest(),
                                        "task": s.learner.library.task, "re_encoded": n})
            speech.note(s, "learner", f"feature spec applied; {n} cases re-encoded")
            s._publish_mode()
        s.revision += 1
        if on_done:
            on_done(error)

    s.worker.submit(job, done, lane="slow")
    return []


def library_action(s, action: str, path: str | None = None, on_done=None) -> None:
    """`new` / `open` (switch to the library file `path`), `export` (CSV of the cases to `path`),
    `download` (the CSV as text, for a browser: `on_done(error, text)`; `path` names it), `clear`
    (delete every case of the task). `library_report` says how it went."""
    if action not in ("new", "open", "export", "download", "clear"):
        raise ValueError(f"unknown library action {action!r}")
    if action != "clear" and not path:
        raise ValueError(f"library {action} needs a file path")

    def job():
        from learner.core import Learner
        from learner.library import CaseLibrary

        lib = s.learner.library
        if action == "export":
            return f"{lib.export_csv(path)} cases written to {path}"
        if action == "download":
            out = io.StringIO()
            return lib.write_csv(out), out.getvalue()
        if action == "clear":
            lib.clear()
            s.library_epoch += 1
            s.learner.fit()
            return "all cases deleted"
        if action == "new" and Path(path).exists():
            raise ValueError(f"{path} exists already; open it instead")
        if action == "open" and not Path(path).is_file():
            raise ValueError(f"{path}: no such library file")
        new = CaseLibrary(path, lib.task)
        s.learner = Learner(s.learner.spec, new, s.learner.strategy, s.learner.k,
                            auto_fit=False)
        s.library_epoch += 1
        lib.close()
        return f"{path} ({new.count('demonstration')} cases)"

    def done(result, error, finished):
        text = None
        if action == "download" and error is None:
            count, text = result
            result = f"{count} cases sent to your browser as {path}"
        s.library_report = f"{action}: {error or result}"
        if error is not None:
            s._error(f"library {action}", error)
        else:
            # an error about the old library's cases, or a refused library action, is now moot
            s._clear_error(*(f"library {a}" for a in ("new", "open", "export", "clear")),
                           *(("acquire", "revise", "trial", "fit") if action != "export" else ()))
            if action not in ("export", "download"):   # the Library tab reports exports
                speech.note(s, "learner", f"library {action}: {result}")
            s.history.library_size.append((s.now, s.learner.library.count("demonstration")))
            s.library_revision += 1
            s.event("library", action=action, path=path or "", result=str(result))
        s.revision += 1
        if on_done and action == "download":
            on_done(error, text)
        elif on_done:
            on_done(error)

    s.worker.submit(job, done)
