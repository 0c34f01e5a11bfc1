"""Run every benchmark: ``python -m benchmarks [NAME ...]`` (names without ``bench_``)."""
import importlib
import pkgutil
import sys
import time

import benchmarks


def main(argv):
    names = sorted(m.name for m in pkgutil.iter_modules(benchmarks.__path__) if m.name.startswith("bench_"))
    if argv:
        names = [n for n in names if n[len("bench_"):] in argv or n in argv]
    for name in names:
        print(f"== {name}", flush=True)
        t0 = time.perf_counter()
        importlib.import_module(f"benchmarks.{name}").run()
        print(f"   ({time.perf_counter() - t0:.1f} s)\n", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
