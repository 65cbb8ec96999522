#!/usr/bin/env python3
"""Per-file cargo-mutants outcomes over several runs' lists, with mutants made again by hand.

usage: tools/mutants_tally.py HAND_CHECKED DIR...

Each DIR holds a run's caught.txt, missed.txt, timeout.txt and unviable.txt (a later DIR's
outcome of a mutant replaces an earlier one's); HAND_CHECKED lines are 'CAUGHT <mutant>' or
'MISSED <mutant>' (a survivor made again by hand against newer tests) and replace both. A
timeout counts as caught (RELIABILITY.md). Prints, per file, the counts and the caught share
of the viable mutants.
"""
import sys, collections, re, os
over = {}
if os.path.exists(sys.argv[1]):
    for l in open(sys.argv[1]):
        l = l.strip()
        if l:
            k, m = l.split(' ', 1)
            over[m] = k.lower()
res = {}
for d in sys.argv[2:]:
    for kind in ['caught', 'missed', 'timeout', 'unviable']:
        p = f'{d}/{kind}.txt'
        if os.path.exists(p):
            for l in open(p):
                l = l.strip()
                if l: res[l] = kind
for m, k in over.items():
    res[m] = k
tab = collections.defaultdict(collections.Counter)
for m, k in res.items():
    tab[m.split(':')[0]][k] += 1
for f in sorted(tab):
    c = tab[f]; viable = c['caught'] + c['missed'] + c['timeout']
    print(f"{f}: caught {c['caught']} timeout {c['timeout']} missed {c['missed']} unviable {c['unviable']} -> {(c['caught']+c['timeout'])/viable*100:.1f} % of {viable} viable")
