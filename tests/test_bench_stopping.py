"""The rule by which a simulated teacher stops teaching a level."""
from bench.stopping import ROUND_CAP, Attempt, stop_reason


def attempts(*pairs):
    return [Attempt(score=s, won=w) for s, w in pairs]


def test_keeps_teaching_at_first():
    assert stop_reason([]) is None
    assert stop_reason(attempts((100, False))) is None
    assert stop_reason(attempts((100, True))) is None  # one clear is not enough


def test_two_clears_in_last_three():
    assert stop_reason(attempts((100, True), (50, False), (120, True))) == "cleared"
    assert stop_reason(attempts((100, True), (120, True))) == "cleared"
    # two clears, but not within the last three attempts
    assert stop_reason(attempts((100, True), (120, True), (0, False), (10, False), (20, False))) != "cleared"


def test_plateau_when_last_four_do_not_beat_the_best_before():
    assert stop_reason(attempts((500, False), (100, False), (200, False), (500, False), (300, False))) == "plateau"
    # the fourth-last attempt improved: keep going
    assert stop_reason(attempts((500, False), (600, False), (200, False), (500, False), (300, False))) is None
    # only four attempts: nothing to compare them against yet
    assert stop_reason(attempts((500, False), (100, False), (200, False), (300, False))) is None


def test_cap():
    rising = attempts(*[(10 * i, False) for i in range(ROUND_CAP)])
    assert stop_reason(rising[:-1]) is None
    assert stop_reason(rising) == "cap"
    assert stop_reason(rising[:3], cap=3) == "cap"
