"""Memory and time of many resets of a domain that draws a new drum every episode.

    python -m experiments.bench_resets [--resets 10000] [--json]

Resets one ``VRDLanderEnv`` whose domain draws ``spring_max_force_N`` (a new synthesised drum at
every reset) and prints the resident memory (RSS) and the mean reset time at intervals, with the
number of drum tables the environment holds. A bounded cache shows flat memory and flat reset
times; one that never evicts grows by the size of a drum's table and design per reset.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time

from vrd_gym.envs.lander import VRDLanderEnv

DOMAIN = {"spring_max_force_N": (212.0, 260.0)}


def rss_mb() -> float:
    """Resident memory of this process now [MB] (the peak where /proc is not readable)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3


def run(resets: int = 10_000, report_every: int = 1000) -> dict:
    env = VRDLanderEnv(domain=DOMAIN)
    env.reset(seed=0)
    rows = []
    t_last = time.perf_counter()
    for k in range(1, resets + 1):
        env.reset()
        if k % report_every == 0 or k == resets:
            now = time.perf_counter()
            n = k - (rows[-1]["resets"] if rows else 0)
            rows.append({"resets": k, "rss_mb": rss_mb(),
                         "mean_reset_ms": 1e3 * (now - t_last) / n,
                         "drum_tables": env._batch.tables.n_designs,
                         "table_rows": int(env._batch.tables.array.shape[0])})
            t_last = now
    env.close()
    first, last = rows[0], rows[-1]
    return {"domain": DOMAIN, "resets": resets, "intervals": rows,
            "rss_growth_mb": last["rss_mb"] - first["rss_mb"],
            "reset_time_ratio_last_first": last["mean_reset_ms"] / first["mean_reset_ms"]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resets", type=int, default=10_000)
    parser.add_argument("--report-every", type=int, default=1000)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    res = run(args.resets, args.report_every)
    if args.json:
        print(json.dumps(res))
        return 0
    print(f"{res['resets']} resets of VRDLanderEnv(domain={DOMAIN})")
    print(f"{'resets':>8} {'RSS [MB]':>10} {'reset [ms]':>11} {'drum tables':>12}"
          f" {'table rows':>11}")
    for r in res["intervals"]:
        print(f"{r['resets']:>8} {r['rss_mb']:>10.1f} {r['mean_reset_ms']:>11.2f}"
              f" {r['drum_tables']:>12} {r['table_rows']:>11}")
    print(f"RSS growth after the first interval: {res['rss_growth_mb']:+.1f} MB; reset time, last "
          f"interval over first: {res['reset_time_ratio_last_first']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
