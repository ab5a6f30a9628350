"""Darwin's turn: he retrieves a solution for the current state packet on the learner thread (with a
recorded tie-breaking seed), asks for a demonstration when its confidence is too low, plans the drag
from the solution by inverse kinematics, and plays it with his arm; the body's events (his arm sets
off, his finger touches down, lifts, is back) move the turn on and his lift is the touch the tablet
gets. It also publishes his joint states. It owns the retrieval and motion topics and the latencies of
his turn; it must not acquire or revise cases (app.acquisition), choose when his turn comes
(app.turns) or draw anything (app.frame)."""
from __future__ import annotations

import time

from app import acquisition, speech, turns
from web_tablet.ballistics import solution_launch

JOINT_STATES_REST_S = 1.0       # joint states are published at 30 Hz while moving, 1 Hz at rest


def start(s) -> None:
    """Darwin retrieves a solution for the current state and, unless he asks for help, plays it."""
    with s.lock:
        if s.phase not in ("teacher",) or s.tablet.game.phase != "aiming" or s.drag is not None:
            return
        turns.go(s, "thinking")
        s._turn_started = time.perf_counter()
        s.resume_darwin = False
        state_xml = s._last_state_xml = s.tablet.state_packet()
        s.event("turn", who="darwin")
        s.revision += 1
        turn = s._turn_started
        # he looks at the tablet and thinks visibly; his reach waits for the gesture to end
        s._thought = s.body.behave("thinking").speech
        screen, game, rest = s.tablet.screen, s.tablet.game, s.body.rest_pose()
        seed = s._tie_seeds.getrandbits(63)

        def job():
            epoch = s.library_epoch
            proposal = s.learner.propose(state_xml, seed=seed)
            everyone = s.learner.retrieve(state_xml, k=max(1, s.learner.library.count("demonstration")))
            start_px, end_px = screen.drag_for_launch(*solution_launch(proposal.solution, game))
            plan = s.body.plan(start_px, end_px, rest)
            distances = dict(zip((int(i) for i in everyone.case_ids), map(float, everyone.distances)))
            return proposal, distances, (plan, start_px, end_px, epoch)

        def done(found, error, finished):
            if s.phase != "thinking" or s._turn_started != turn:
                return  # interrupted meanwhile
            if error is not None:
                turns.go(s, "teacher")
                return ask_for_help(s, str(error))
            proposal, s.last_all_distances, planned = found
            on_proposal(s, proposal, state_xml, planned)

        s.worker.submit(job, done)


def on_proposal(s, proposal, state_xml: str, planned) -> None:
    """His retrieval answered: publish it, then ask for help or set his arm off."""
    r = proposal.retrieval
    s.last_retrieval = r
    s.revision += 1
    s.publish("/learner/retrieval", {
        "strategy": s.learner.strategy, "k": s.learner.k, "state_xml": state_xml,
        "case_ids": [int(i) for i in r.case_ids],
        "distances": [float(d) for d in r.distances], "weights": {k: float(v) for k, v in r.weights.items()},
        "confidence": float(r.confidence), "solution": dict(proposal.solution), "seed": r.seed, "fit": r.fit})
    if s.settings.ask_for_help and r.confidence > s.settings.help_threshold:
        turns.go(s, "teacher")
        return ask_for_help(s, f"predicted error {r.confidence:.2f} > {s.settings.help_threshold:.2f}")
    plan, start_px, end_px, epoch = planned
    if s._turn_started is not None:
        s.plan_latency = time.perf_counter() - s._turn_started
    # he goes on thinking until his thinking gesture is over and his arm sets off ("first-frame")
    motion = s.body.play_touch(plan, start_px, end_px)
    s._darwin_drag = (start_px, end_px, proposal, state_xml, epoch)
    s.publish("/robot/motion", motion)


def ask_for_help(s, why: str) -> None:
    s.event("help", why=why)
    behave(s, "ask_help")


def behave(s, event: str) -> None:
    """Darwin shows the behaviour for `event` (app.motion) and says its line."""
    speech.voice(s, s.body.behave(event))


def advance_body(s, dt: float) -> None:
    """Move his body on by `dt`; its events move his turn on; publish his joint states."""
    for what in s.body.advance(dt):
        if what == "first-frame" and s._turn_started is not None and s.phase == "thinking":
            turns.go(s, "moving")
            s.revision += 1
        elif what == "touch-down" and s.phase == "moving":
            s.revision += 1   # "reaches" becomes "pulls" in the panel
            s.event("touch_down", who="darwin")
        elif what == "lift" and s.phase == "moving":
            start_px, end_px, proposal, state_xml, epoch = s._darwin_drag
            result, _ = s.tablet.touch(start_px, end_px, 0.0, s.body.drag_seconds(), "robot")
            acquisition.on_touch(s, result.packet, state_xml, "robot", proposal=proposal, epoch=epoch)
        elif what == "done" and s.phase == "retreating":
            turns.go(s, "teacher")
    now = s.now
    if s.body.moving or now - s._last_joint_pub >= JOINT_STATES_REST_S:
        s._last_joint_pub = now
        joints = s.body.joints()
        s.publish("/robot/joint_states", {"names": list(joints), "positions": list(joints.values())})
