"""Summary of a benchmark sitting: reads the result lines `<code> ranks=<n> ... particle_steps_per_s=<x>`
of sitting.sh / wet_sitting.sh from the file given and prints the medians per code and thread/rank
count, their ranges, the ratios drum/code, each code's 2-over-1 gain, and the same from each code's
best round.   python3 summarize.py LINES
"""
import re, sys, statistics
rows = {}
for line in open(sys.argv[1]):
    m = re.match(r"(\w+) ranks=(\d+).*particle_steps_per_s=([0-9.eE+-]+)", line)
    if m:
        rows.setdefault((m[1], int(m[2])), []).append(float(m[3]))
med = {k: statistics.median(v) for k, v in rows.items()}
print("| code | threads/ranks | median | range | drum / code |")
print("|---|---|---|---|---|")
for (code, n), v in sorted(rows.items(), key=lambda kv: (kv[0][1], kv[0][0])):
    ratio = med.get(("drum", n), float("nan")) / med[(code, n)]
    print(f"| {code} | {n} | {med[(code, n)]:.3e} | {min(v):.3e}-{max(v):.3e} | {ratio:.2f} |")
def two_over_one(stat, label):
    for code in sorted({c for c, _ in rows}):
        if (code, 1) in stat and (code, 2) in stat:
            print(f"{code}: {label} = {stat[(code, 2)] / stat[(code, 1)]:.2f}")
two_over_one(med, "2 over 1")
# The host's noise only ever slows a round (other tenants' cache and memory
# traffic), so each code's fastest round is a second estimate of its speed,
# less hostage to the host than the median; both are printed, neither chosen.
best = {k: max(v) for k, v in rows.items()}
for (code, n) in sorted(best, key=lambda k: (k[1], k[0])):
    if code != "drum" and ("drum", n) in best:
        print(f"best rounds, {n} thread(s)/rank(s): drum / {code} = {best[('drum', n)] / best[(code, n)]:.2f}")
two_over_one(best, "best 2 over best 1")
