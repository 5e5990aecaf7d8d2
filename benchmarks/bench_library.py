"""Time the embedded motion library: generation per kind (wall and CPU seconds), counts.

Run: ``python benchmarks/bench_library.py`` (target: under 30 s per kind).
"""

from __future__ import annotations

import time

from topoik_robot.character import Character
from topoik_robot.motions import library


def main() -> None:
    char = Character()
    print(f"library {library.LIBRARY_VERSION}")
    for kind in library.KINDS:
        stats: dict = {}
        cpu = time.process_time()
        q, sources, _, _ = library.generate(kind, char, stats=stats)
        cpu = time.process_time() - cpu
        print(f"{kind:7s} generated {stats['generated']:5d}  dropped {stats['dropped']:4d} "
              f"(audit {stats['dropped_audit']}, range {stats['dropped_range']})  kept {len(q):5d}"
              f"  sources {len(sources):3d}  wall {stats['seconds']:5.1f} s  cpu {cpu:5.1f} s")


if __name__ == "__main__":
    main()
