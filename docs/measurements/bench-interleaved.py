#!/usr/bin/env python3
"""Two builds of a criterion bench run alternately on one core, to compare them on a host whose speed drifts.

BEFORE and AFTER (bench executables, e.g. the `target/release/deps/render-*` that `cargo bench -p msnet-render --bench
render --no-run` prints, one of them built from the older commit in a worktree with its own CARGO_TARGET_DIR), run
alternately ROUNDS times on one core (RAYON_NUM_THREADS=1), FILTER selecting the benchmarks. Prints, per round and
build, each `..._network...` figure over its `..._table...` twin from the same run (the renderer's networks-over-table
ratio), then every benchmark's throughputs and median per build.
Measured (`render` bench on an AMD EPYC with AVX-512, e31f772 against 4af7c14, three runs of four rounds):
order3_network medians 4.44 / 3.77 / 3.74 against 5.25 / 3.93 / 5.04 M queries/s; network over table 1.81-3.61x
against 2.19-3.22x (docs/method.md, "Speed").
Usage: docs/measurements/bench-interleaved.py BEFORE AFTER [ROUNDS] [FILTER]
       (defaults 4 and 'order3_(table|network)(_images)?$'; about 40 s a round for the default filter)"""
import os
import re
import statistics
import subprocess
import sys

if len(sys.argv) < 3:
    sys.exit(__doc__)
builds = {'before': sys.argv[1], 'after': sys.argv[2]}
rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 4
selection = sys.argv[4] if len(sys.argv) > 4 else 'order3_(table|network)(_images)?$'
env = dict(os.environ, RAYON_NUM_THREADS='1')
UNIT = {'G': 1e3, 'M': 1.0, 'K': 1e-3, '': 1e-6}
runs = {b: {} for b in builds}
for r in range(rounds):
    order = list(builds.items()) if r % 2 == 0 else list(reversed(builds.items()))
    for build, exe in order:
        out = subprocess.run([exe, '--bench', selection], capture_output=True, text=True, env=env).stdout
        name = None
        for line in out.splitlines():
            m = re.match(r'^\S+/(\S+)', line)
            if m and not line.startswith(' '):
                name = m.group(1)
            m = re.search(r'thrpt:\s+\[\S+ \S+ (\S+) (\S?)elem/s', line)
            if m and name and '%' not in line:
                runs[build].setdefault(name, []).append(float(m.group(1)) * UNIT[m.group(2)])
                name = None
    ratios = []
    for build in builds:
        got = runs[build]
        pairs = [(k, k.replace('table', 'network')) for k in got if 'table' in k]
        ratios.append(build + ' ' + ', '.join(f'{n} / {k} {got[n][-1] / got[k][-1]:.2f}x'
                                             for k, n in pairs if n in got))
    print(f'round {r + 1}: ' + ' | '.join(ratios), flush=True)
for build in builds:
    for name, v in runs[build].items():
        print(f'{build} {name}: median {statistics.median(v):.3f} M/s ({" ".join(f"{x:.3f}" for x in v)})')
