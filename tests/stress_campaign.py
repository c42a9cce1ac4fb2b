"""A stress campaign: draw scenes like tests/test_stress.py and record every outcome.

The pytest test stops at its first failure (and shrinks it); a campaign runs on and
writes one JSON line per scene (the spec, the outcome, the failure's message), so a
long local run finds many failures at once. Each recorded failure is then reduced and
pinned as an ``@example`` of the test::

    PYTHONPATH=$PWD nice python tests/stress_campaign.py --examples 300 \\
        --max-duration 1.0 --out /tmp/stress.jsonl
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import traceback
from pathlib import Path

from hypothesis import HealthCheck, Phase, given, settings

sys.path.insert(0, str(Path(__file__).parent))

from stress_scenes import stress_scenes  # noqa: E402
from test_stress import check_spec  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--examples", type=int, default=100)
    ap.add_argument("--max-duration", type=float, default=1.0)
    ap.add_argument("--max-samples", type=int, default=200_000)
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="stress-"))
    counts: dict[str, int] = {}

    @settings(max_examples=args.examples, deadline=None, database=None,
              phases=[Phase.generate], suppress_health_check=list(HealthCheck))
    @given(spec=stress_scenes(args.max_duration, args.max_samples))
    def campaign(spec) -> None:
        t0 = time.time()
        try:
            outcome, msg = check_spec(spec, tmp), ""
        except AssertionError as exc:
            outcome, msg = "FAIL", str(exc).splitlines()[0]
        except Exception as exc:  # a crash: any other exception type
            outcome = f"CRASH {type(exc).__name__}"
            msg = "".join(traceback.format_exception(exc)[-3:])
        counts[outcome] = counts.get(outcome, 0) + 1
        with args.out.open("a") as fh:
            fh.write(json.dumps({"outcome": outcome, "msg": msg, "wall_s": time.time() - t0,
                                 "spec": spec}) + "\n")
        print(f"{sum(counts.values())}: {outcome} {msg[:150]}", flush=True)

    if args.seed is not None:
        from hypothesis import seed
        campaign = seed(args.seed)(campaign)
    campaign()
    print(json.dumps(counts))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
