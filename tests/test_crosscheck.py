# SPDX-License-Identifier: GPL-2.0-or-later
"""YADE against lattice_ref on the same small L-specimen (same mesh), elastic and with damage:
the load-force histories agree, and agree better at a smaller time step; at the finest step the
cracked facets and the dissipated energy agree; the quasi-static case by YADE's mass scaling
agrees with lattice_ref's static solver. The runs are the quick study's group ``crosscheck``
(verification/study-quick.yaml), run here as the workflow runs them (verification.runner), so
the test and the study check the same cases (the quasi-static pair to a shorter end)."""
import os
import subprocess

import pytest

from lattice_ref.results import read_results
from verification import study as st
from verification.analysis.compare import compare_histories

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

pytestmark = pytest.mark.yade

L2_TOLERANCE = 0.02           # relative L2 difference of the load-force histories, finest step
PEAK_TOLERANCE = 0.02         # relative difference of the peaks, finest step
CONVERGENCE = 0.6             # halving dt cuts the L2 difference at least by this factor
JACCARD_MIN = 0.95            # |A n B| / |A u B| of the facet sets with D > 0.5, finest step
DISSIPATION_TOLERANCE = 0.005  # relative difference of the dissipated energies, finest step
QS_PEAK_TOLERANCE = 0.01      # YADE mass-scaled quasi-static vs lattice_ref static: the peaks
CRACKED = 0.5


def _run_group(root, group, rate=None, extra=()) -> dict:
    """The quick study's runs of ``group`` (at ``rate``, if given) in ``root``, YADE's first (the
    lattice_ref runs take their dt from them), as verification.runner runs them, with the options
    ``extra`` after the study's: {id: folder}."""
    plan = st.load_plan(os.path.join(ROOT, st.QUICK_YAML))
    runs = [plan.runs[i] for i in plan.groups[group]
            if rate is None or plan.runs[i].tags["rate_m_s"] == rate]
    folders = {r.id: os.path.join(root, r.id) for r in runs}
    for run in sorted(runs, key=lambda r: r.engine != "yade"):
        flags = ["--dt-from", folders[run.dt_from]] if run.dt_from else []
        proc = subprocess.run(["/usr/bin/python3", "-m", "verification.runner", "--out",
                               folders[run.id], *flags, "--", *run.command, *extra],
                              cwd=ROOT, capture_output=True, text=True, timeout=1800)
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return folders


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """{(elastic, dt): (YADE's results, lattice_ref's)} of the dynamic cross-check runs."""
    folders = _run_group(str(tmp_path_factory.mktemp("crosscheck")), "crosscheck", rate=2.4)
    results = {i: read_results(f) for i, f in folders.items()}
    runs = {}
    for i, a in results.items():
        if i.startswith("yade/"):
            b = results["lattice_ref/" + i[len("yade/"):]]
            assert a["run"]["dt_s"] == b["run"]["dt_s"] and a["run"]["n_facets"] == b["run"]["n_facets"]
            runs[(a["run"]["elastic"], a["run"]["dt_s"])] = (a, b)
    assert len(runs) == 4                   # elastic and damage, two time steps each
    return runs


def _levels(study, elastic):
    return sorted(((dt, pair) for (el, dt), pair in study.items() if el == elastic), reverse=True)


@pytest.mark.parametrize("elastic", [True, False])
def test_engines_agree_and_converge_together(study, elastic):
    (coarse_dt, coarse), (fine_dt, fine) = [
        (dt, compare_histories(a["response"], b["response"], "force_N", "time_s"))
        for dt, (a, b) in _levels(study, elastic)]
    print(f"\nelastic={elastic}: dt {coarse_dt:.3g} s -> rel L2 {coarse['rel_l2_diff']:.4f}, peak "
          f"{coarse['peak_rel_diff']:+.4f}; dt {fine_dt:.3g} s -> rel L2 {fine['rel_l2_diff']:.4f}, "
          f"peak {fine['peak_rel_diff']:+.4f}")
    assert fine["rel_l2_diff"] < L2_TOLERANCE and abs(fine["peak_rel_diff"]) < PEAK_TOLERANCE
    assert fine["rel_l2_diff"] < CONVERGENCE * coarse["rel_l2_diff"]


def test_cracked_facets_and_dissipation_agree(study):
    _, (a, b) = _levels(study, False)[-1]
    cracked_a, cracked_b = a["facets"]["damage"] > CRACKED, b["facets"]["damage"] > CRACKED
    jaccard = (cracked_a & cracked_b).sum() / (cracked_a | cracked_b).sum()
    da, db = a["response"]["dissipated_J"].iloc[-1], b["response"]["dissipated_J"].iloc[-1]
    print(f"\nfinest step: {cracked_a.sum()} / {cracked_b.sum()} cracked facets, Jaccard "
          f"{jaccard:.3f}; dissipated {da:.4g} / {db:.4g} J ({da / db - 1:+.3%})")
    assert cracked_b.sum() > 100                      # a real crack pattern
    assert jaccard >= JACCARD_MIN
    assert abs(da / db - 1) <= DISSIPATION_TOLERANCE


def test_quasi_static_case_agrees(tmp_path):
    """The same small L at the paper's 0.25 mm/s: YADE by mass scaling (run at 0.01 m/s), lattice_ref
    by its static solver, past the peak: the peak loads agree. The runs end at 0.15 mm, not the
    study's 0.4 mm: past the peak (at 0.07 mm; the load is down to 61 % at 0.15 mm), in half the
    time (14.5 against 30.3 s on idle cores). lattice_ref's peak is that of the run to 0.4 mm bit
    for bit; YADE's differs by 0.03 %, its rows being every steps / ROWS steps
    (yade_scripts/facetlaw.py)."""
    folders = _run_group(str(tmp_path), "crosscheck", rate=2.5e-4, extra=("--u-end", "1.5e-4"))
    a, b = (read_results(folders[i]) for i in sorted(folders, key=lambda i: not i.startswith("yade")))
    pa, pb = a["run"]["peak_force_N"], b["run"]["peak_force_N"]
    print(f"\nquasi-static peaks: YADE (mass-scaled) {pa:.2f} N at {1e3 * a['run']['disp_at_peak_m']:.4f} "
          f"mm, lattice_ref (static) {pb:.2f} N at {1e3 * b['run']['disp_at_peak_m']:.4f} mm "
          f"({pa / pb - 1:+.3%})")
    assert a["run"]["engine"] == "yade" and b["run"]["mode"] == "quasi-static"
    assert abs(pa / pb - 1) <= QS_PEAK_TOLERANCE
