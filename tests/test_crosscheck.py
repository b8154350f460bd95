"""YADE against lattice_ref on the same small L-specimen (same mesh), elastic and with damage:
the load-force histories agree, and agree better at a smaller time step (verification/crosscheck.py)."""
import pytest

from lattice_ref.results import read_results
from verification.compare import compare_histories
from verification.crosscheck import run_study

pytestmark = pytest.mark.yade


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    folders = run_study(str(tmp_path_factory.mktemp("crosscheck")), levels=(0.8, 0.4), log=lambda _: None)
    diffs = {}
    for yade, ref in zip(folders[::2], folders[1::2]):
        a, b = read_results(yade), read_results(ref)
        assert a["run"]["dt_s"] == b["run"]["dt_s"] and a["run"]["n_facets"] == b["run"]["n_facets"]
        key = (a["run"]["elastic"], a["run"]["dt_s"])
        diffs[key] = compare_histories(a["response"], b["response"], "force_N", "time_s")
    return diffs


@pytest.mark.parametrize("elastic", [True, False])
def test_engines_agree_and_converge_together(study, elastic):
    (coarse_dt, coarse), (fine_dt, fine) = sorted(
        ((dt, d) for (el, dt), d in study.items() if el == elastic), reverse=True)
    print(f"\nelastic={elastic}: dt {coarse_dt:.3g} s -> rel L2 {coarse['rel_l2_diff']:.4f}, peak "
          f"{coarse['peak_rel_diff']:+.4f}; dt {fine_dt:.3g} s -> rel L2 {fine['rel_l2_diff']:.4f}, "
          f"peak {fine['peak_rel_diff']:+.4f}")
    assert fine["rel_l2_diff"] < 0.02 and abs(fine["peak_rel_diff"]) < 0.02
    assert fine["rel_l2_diff"] < 0.6 * coarse["rel_l2_diff"]
