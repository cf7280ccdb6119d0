"""Ours (Fast Downward + policy + DMP) against the IDTMP-style baseline (Z3 + RRT-Connect), thesis Fig. 3.7.

The short version of `dmptamp bench planning`: plan lengths 1 … 6, two random 3×3 tasks each, both
planners in this process, every plan validated and executed in the simulator; then the motion-only
comparison on our plans' actions.  The full run (to 10 actions, where the thesis puts IDTMP at ≈ 10 s)
is `dmptamp bench planning`.
"""

from __future__ import annotations

from dmptamp.cli.bench import report
from dmptamp.config import Config
from dmptamp.experiments.comparison import ComparisonSpec, compare, to_json
from dmptamp.experiments.training import train


def main() -> None:
    policy = train(Config(), seed=0).policy
    spec = ComparisonSpec(max_length=6, tasks_per_length=2, seed=0)
    print(report(to_json(spec, compare(policy, spec))))


if __name__ == "__main__":
    main()
