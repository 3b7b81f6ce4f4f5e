"""Keep a random sample of a cosmic-ray session's mutants (the rest are deleted before ``cosmic-ray exec``), or
print a random sample of a mutmut module's mutant names (to pass to ``mutmut run``).

    python scripts/cr_sample.py SESSION.sqlite N_PER_MODULE SEED
    python scripts/cr_sample.py --mutmut mutants/agents/policies/tpm.py.meta N SEED

The compiled kernels are too slow to mutation-test in full here (every mutant of an @njit source either recompiles
for 30-60 s, or runs its tests with NUMBA_DISABLE_JIT=1); docs/reliability.md reports the sampled kill rates with
this command. The sample is uniform per module, drawn with ``random.Random(SEED)`` from the mutations ordered by
(module, operator, occurrence, position): the same seed gives the same sample from any session of the same source.
"""
from __future__ import annotations

import random
import sqlite3
import sys


def mutmut_sample(meta_path: str, n: int, seed: int) -> list[str]:
    """``n`` mutant names drawn with ``random.Random(seed)`` from a mutmut 3 ``.meta`` file (sorted names)."""
    import json
    with open(meta_path) as f:
        names = sorted(json.load(f)["exit_code_by_key"])
    return sorted(random.Random(seed).sample(names, min(n, len(names))))


def main(argv: list[str]) -> int:
    if argv and argv[0] == "--mutmut":
        picked = mutmut_sample(argv[1], int(argv[2]), int(argv[3]))
        print("\n".join(picked))
        return 0
    path, n, seed = argv[0], int(argv[1]), int(argv[2])
    con = sqlite3.connect(path)
    # ordered by what the mutation IS (job ids are random UUIDs, new at every ``cosmic-ray init``), so that the same
    # seed draws the same mutants from any session of the same source
    rows = con.execute("SELECT job_id, module_path FROM mutation_specs ORDER BY module_path, operator_name, "
                       "occurrence, start_pos_row, start_pos_col").fetchall()
    by_module: dict[str, list[str]] = {}
    for job, mod in rows:
        by_module.setdefault(mod, []).append(job)
    rng = random.Random(seed)
    keep = set()
    for mod, jobs in sorted(by_module.items()):
        keep.update(rng.sample(jobs, min(n, len(jobs))))
        print(f"{mod}: {min(n, len(jobs))} of {len(jobs)} mutants kept")
    drop = [(j,) for j, _ in rows if j not in keep]
    con.executemany("DELETE FROM mutation_specs WHERE job_id = ?", drop)
    con.executemany("DELETE FROM work_items WHERE job_id = ?", drop)
    con.commit()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
