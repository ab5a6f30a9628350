"""Specs and packets shared by the learner's tests (synthetic XML tasks, not the slingshot)."""
from __future__ import annotations

import numpy as np

SMALL_SPEC = """<taskSpec name="toy">
  <problem packet="state">
    <feature name="score" type="int">
      <extract>number(/state/@score)</extract>
      <metric name="range" min="0" max="100"/>
    </feature>
    <feature name="pigs" type="pointset">
      <extract>/state/pigs/pig</extract>
      <coord>number(@x)</coord>
      <coord>number(@y)</coord>
      <metric name="pointset" scale="3"/>
    </feature>
  </problem>
  <solution packet="touch">
    <feature name="angle" type="float">
      <extract>number(/touch/launch/@angle)</extract>
      <metric name="circular"/>
    </feature>
  </solution>
  <outcome packet="shotResult">
    <score>number(/shotResult/@scoreGained)</score>
    <killed>number(/shotResult/@pigsKilled)</killed>
    <success>/shotResult/@won = 'true'</success>
  </outcome>
  <retrieval strategy="adaptive" k="2"/>
  <reuse method="weighted-mean"/>
</taskSpec>
"""


def toy_state(score: int, pigs=()) -> str:
    body = "".join(f'<pig x="{x}" y="{y}"/>' for x, y in pigs)
    return f'<state score="{score}"><pigs>{body}</pigs></state>'


def toy_touch(angle: float) -> str:
    return f'<touch><launch accepted="true" angle="{angle}"/></touch>'


def synthetic_spec(n_features: int, strategy: str = "adaptive", k: int = 1) -> str:
    """A task with n numeric problem features x0.. (range [0, 1]) and one numeric solution y."""
    features = "".join(
        f'<feature name="x{i}" type="float"><extract>number(/p/@x{i})</extract>'
        f'<metric name="range" min="0" max="1"/></feature>' for i in range(n_features))
    return (f'<taskSpec name="synthetic"><problem packet="p">{features}</problem>'
            '<solution packet="s"><feature name="y" type="float"><extract>number(/s/@y)</extract>'
            '<metric name="range"/></feature></solution>'
            f'<retrieval strategy="{strategy}" k="{k}"/><reuse method="weighted-mean"/></taskSpec>')


def synthetic_packets(x: np.ndarray, y: np.ndarray) -> list[tuple[str, str, None, None]]:
    rows = []
    for xi, yi in zip(x, y):
        attrs = " ".join(f'x{j}="{v!r}"' for j, v in enumerate(map(float, xi)))
        rows.append((f"<p {attrs}/>", f'<s y="{float(yi)!r}"/>', None, None))
    return rows


def sparse_task(n: int, rng: np.random.Generator, noise: float = 0.05):
    """8 features, only x0..x2 matter (the learner notes' task A)."""
    x = rng.uniform(0, 1, (n, 8))
    y_clean = 0.5 * np.sin(2 * np.pi * x[:, 0]) + x[:, 1] + 0.5 * x[:, 2] ** 2
    return x, y_clean + rng.normal(0, noise, n), y_clean


def dense_task(n: int, rng: np.random.Generator, noise: float = 0.02):
    """8 features that all matter equally (the notes' no-harm control)."""
    x = rng.uniform(0, 1, (n, 8))
    y_clean = x.mean(axis=1)
    return x, y_clean + rng.normal(0, noise, n), y_clean
