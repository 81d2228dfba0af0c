"""persimon._sparse against scipy.sparse, side by side: what the threshold of scipy's product is.

The default solve builds its matrices with ``persimon._sparse.Csr`` (numpy only) so that it
need not import scipy.sparse (about 0.13 s in a fresh process, timed here too). numpy's product
``A @ x`` is slower per stored entry than scipy's C loop, so from ``SCIPY_PRODUCT_NNZ`` entries
``Csr`` hands products to scipy. For a few sizes of a point-row-like matrix (``--per-row``
entries per row over ``--cols`` columns), best of ``--repeat``, interleaved:

* construction from triplets (``Csr.from_coo`` / ``csr_array((v, (r, c)))``),
* the product with a dense vector (numpy path forced / scipy),
* selecting rows (``take_rows`` / fancy indexing), side by side stacking (``hstack``).

    .venv/bin/python benchmarks/bench_sparse.py [--repeat 7] [--json /tmp/sparse.json]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import scipy.sparse as sps

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import machine

import persimon._sparse as sparse
from persimon._sparse import Csr, hstack


def best(f: Callable[[], object], repeat: int) -> float:
    out = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        out = min(out, time.perf_counter() - t0)
    return out


def fresh(code: str, repeat: int) -> float:
    return best(lambda: subprocess.run([sys.executable, "-c", code], check=True), repeat)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--cols", type=int, default=800)
    ap.add_argument("--per-row", type=int, default=8)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    numpy_only = fresh("import numpy", args.repeat)
    with_sparse = fresh("import numpy, scipy.sparse", args.repeat)
    print(f"fresh process: numpy {numpy_only:.3f} s, numpy + scipy.sparse {with_sparse:.3f} s "
          f"(scipy.sparse +{with_sparse - numpy_only:.3f} s); products from "
          f"{sparse.SCIPY_PRODUCT_NNZ:,} entries go to scipy")
    rows = []
    for n in (12_500, 62_500, 250_000, 625_000):
        k = args.per_row
        r = np.repeat(np.arange(n), k)
        c = rng.integers(0, args.cols, n * k)
        v = rng.random(n * k)
        ours = Csr.from_coo(r, c, v, (n, args.cols))
        ref = sps.csr_array((v, (r, c)), shape=(n, args.cols))
        x = rng.random(args.cols)
        idx = rng.integers(0, n, max(n // 20, 1))
        saved = sparse.SCIPY_PRODUCT_NNZ
        sparse.SCIPY_PRODUCT_NNZ = 1 << 62  # the library's numpy path, whatever the size
        try:
            numpy_product = best(lambda ours=ours, x=x: ours @ x, args.repeat)
        finally:
            sparse.SCIPY_PRODUCT_NNZ = saved
        row = {
            "nnz": int(ours.nnz),
            "from_coo_s": best(lambda r=r, c=c, v=v, n=n: Csr.from_coo(r, c, v, (n, args.cols)),
                               args.repeat),
            "scipy_from_coo_s": best(
                lambda r=r, c=c, v=v, n=n: sps.csr_array((v, (r, c)), shape=(n, args.cols)),
                args.repeat),
            "numpy_product_s": numpy_product,
            "scipy_product_s": best(lambda ref=ref, x=x: ref @ x, args.repeat),
            "take_rows_s": best(lambda ours=ours, idx=idx: ours.take_rows(idx), args.repeat),
            "scipy_take_rows_s": best(lambda ref=ref, idx=idx: ref[idx], args.repeat),
            "hstack_s": best(lambda ours=ours: hstack([ours, ours]), args.repeat),
            "scipy_hstack_s": best(lambda ref=ref: sps.hstack([ref, ref], format="csr"),
                                   args.repeat),
        }
        rows.append(row)
        print(f"{row['nnz']:>10,} entries: from_coo {row['from_coo_s'] * 1e3:7.2f} ms (scipy "
              f"{row['scipy_from_coo_s'] * 1e3:7.2f}); A @ x numpy {numpy_product * 1e3:6.2f} ms "
              f"(scipy {row['scipy_product_s'] * 1e3:6.2f}, {numpy_product / row['nnz'] * 1e9:.1f}"
              f" vs {row['scipy_product_s'] / row['nnz'] * 1e9:.1f} ns per entry); take_rows "
              f"{row['take_rows_s'] * 1e3:.2f} ms (scipy {row['scipy_take_rows_s'] * 1e3:.2f}); "
              f"hstack {row['hstack_s'] * 1e3:.2f} ms (scipy {row['scipy_hstack_s'] * 1e3:.2f})")
    if args.json:
        Path(args.json).write_text(json.dumps(
            {"benchmark": "sparse", "machine": machine(), "numpy_import_s": numpy_only,
             "numpy_scipy_sparse_import_s": with_sparse, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
