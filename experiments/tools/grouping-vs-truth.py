#!/usr/bin/python3
"""Compares the co-clustered grasp groups of the task experiment (grouping.json, found by
handpose-crossval from the first pass's confusion matrix) with the simulator's own grasp
families (truth file: classes/name, classes/group). Evaluation only: the method never reads
the truth. Prints a Markdown section (contingency table, purity, adjusted Rand index).
Usage: grouping-vs-truth.py GROUPING.json TRUTH.h5"""
import json
import sys
from math import comb

import h5py


def adjusted_rand_index(table):
    """Hubert & Arabie (1985) ARI from a contingency table (rows: found, columns: truth)."""
    n = sum(sum(r) for r in table)
    sum_cells = sum(comb(x, 2) for r in table for x in r)
    sum_rows = sum(comb(sum(r), 2) for r in table)
    sum_cols = sum(comb(sum(c), 2) for c in zip(*table))
    expected = sum_rows * sum_cols / comb(n, 2)
    top = 0.5 * (sum_rows + sum_cols)
    return (sum_cells - expected) / (top - expected) if top != expected else 1.0


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    grouping = json.load(open(sys.argv[1]))
    with h5py.File(sys.argv[2], "r") as f:
        names = [x.decode() if isinstance(x, bytes) else str(x) for x in f["classes/name"][()]]
        family = [x.decode() if isinstance(x, bytes) else str(x) for x in f["classes/group"][()]]
    family_of = dict(zip(names, family))
    families = sorted(set(family_of[m] for g in grouping["groups"] for m in g["members"]))
    table = [[sum(family_of[m] == fam for m in g["members"]) for fam in families] for g in grouping["groups"]]
    n = sum(sum(r) for r in table)
    purity = sum(max(r) for r in table) / n
    print("## Found groups against the simulator's grasp families (evaluation only)\n")
    print("The simulator draws each grasp variant from one of four families (thesis fig. 6.21: body,")
    print("top, lying, backhand grasps); the families are in the truth files only, which")
    print("`handpose-crossval` never reads. Members of each co-clustered group by family:\n")
    print("| group | " + " | ".join(families) + " | members |")
    print("|---|" + "---:|" * len(families) + "---|")
    for g, row in zip(grouping["groups"], table):
        print(f"| {g['name']} | " + " | ".join(str(x) for x in row) + " | " + ", ".join(g["members"]) + " |")
    print(f"\nPurity {purity:.3f} (share of variants in their group's majority family); adjusted Rand")
    print(f"index {adjusted_rand_index(table):.3f} (1 = the families exactly, 0 = chance), over {n} variants.")


if __name__ == "__main__":
    main()
