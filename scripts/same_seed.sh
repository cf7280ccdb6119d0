#!/usr/bin/env bash
# Same-seed JSON of the default experiments, for checking that a refactor changes no result:
#   scripts/same_seed.sh OUT_DIR        (then: python scripts/same_seed.py BEFORE_DIR AFTER_DIR)
# Each experiment is small (a few runs) so that the whole set takes a few minutes on 2 cores.
set -euo pipefail
out=${1:?usage: scripts/same_seed.sh OUT_DIR}
bin=${DMPTAMP:-.venv/bin/dmptamp}
mkdir -p "$out"
"$bin" train --out "$out/policy.npz" --json "$out/train.json" --seed 0 > /dev/null
run() { name=$1; shift; "$bin" run --policy "$out/policy.npz" --json "$out/$name.json" "$@" > "$out/$name.txt" || echo "$name: exit $?" >> "$out/exits.txt"; }
run thesis      --runs 6 --seed 11
run vary_sizes  --runs 6 --seed 12 --vary-sizes
run dense       --runs 4 --seed 13 --pitch 0.1 0.065
run faults      --runs 6 --seed 14 --faults 0.3
run intruder    --runs 4 --seed 15 --dynamic intruder
run occupied    --runs 4 --seed 16 --dynamic occupied-target
run moved       --runs 3 --seed 17 --dynamic moved-target
run panda       --runs 3 --seed 18 --robot panda --vary-sizes
run task        --task examples/swap.toml
"$bin" plan --task examples/swap.toml --json "$out/plan.json" > /dev/null
