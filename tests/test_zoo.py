"""The zoo of plants (issue #26): the catalogue, the effective truths, the criteria, one
CI-sized run of the chain, and the calibration-target labels."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

from pneuhaptic.cli import main
from pneuhaptic.cli.zoo import verify_export
from pneuhaptic.errors import ParameterError
from pneuhaptic.physics.lee import lee_flow_slpm, temperature_factor
from pneuhaptic.physics.supply import kg_s_per_slpm
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.sim.relief import check_protected
from pneuhaptic.units import PA_PER_PSI
from pneuhaptic.workflows.comparisons import CALIBRATION, VALIDATION, kind_of
from pneuhaptic.workflows.zoo import REVERSAL_LIMIT_PER_S, criteria, run_zoo
from pneuhaptic.workflows.zoo_plants import effective_truth, inlet_effective_lohm, plants

ROOT = Path(__file__).resolve().parents[1]
RATES = (2.0, 4.0, 8.0, 20.0)


@pytest.fixture(scope="module")
def zoo() -> dict[str, tuple[TwinParams, dict]]:
    return {p.name: (p.params(), effective_truth(p.params())) for p in plants()}


def test_catalogue_has_at_least_8_described_plants_that_load() -> None:
    every = plants()
    assert len(every) >= 8
    for p in every:
        assert p.description and p.provenance, p.name
        assert p.path.name == f"{p.name}.toml"
        TwinParams.load(p.path)  # refuses unknown keys: the file is `params write`'s format


def test_files_are_what_the_generator_writes() -> None:
    # the shipped TOML files are tools/make_zoo.py's output (regenerate, never hand-edit)
    spec = importlib.util.spec_from_file_location("make_zoo", ROOT / "tools" / "make_zoo.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    made = mod.plants()
    assert set(made) == {p.name for p in plants()}
    for p in plants():
        assert p.params() == made[p.name][0], p.name


@pytest.mark.parametrize("rate", RATES)
def test_every_plant_passes_the_protection_gate_at_table1_rates(zoo, rate) -> None:
    for name, (params, _) in zoo.items():
        assert check_protected(params, rate_mm_s=rate).ok, name


def test_zoo_spans_the_issue_ranges(zoo) -> None:
    # issue #26: gas volume 30-150 mL, dead time ~2-12 ms, Lohm +-50 %, heat-transfer time
    # 0.2-3 s, tube 0-1 m, a compliant robot and a load cell, supply 5-30 psig with droop,
    # 10 % valve spread, a force law outside eq. 4's basis
    d = TwinParams()
    truth = [t for _, t in zoo.values()]
    params = [p for p, _ in zoo.values()]
    vol = [t["gas_volume_ml"] for t in truth]
    assert min(vol) <= 31.0 and max(vol) >= 149.0
    dead = [t[v]["dead_time_ms"] for t in truth for v in ("inlet", "outlet")]
    assert min(dead) <= 2.5 and max(dead) >= 11.5
    lohm_ratio = [p.inlet.lohm / d.inlet.lohm for p in params]
    assert min(lohm_ratio) <= 0.51 and max(lohm_ratio) >= 1.49
    tau = [t["heat_transfer_time_s"] for t in truth]
    assert min(tau) <= 0.21 and max(tau) >= 2.9
    tube = [p.line.length_m for p in params]
    assert min(tube) == 0.0 and max(tube) >= 1.0
    assert any(math.isfinite(p.robot.stiffness_n_per_m) and math.isfinite(p.load_cell.natural_frequency_hz)
               for p in params)
    sup = [(p.environment.supply_psig, p.supply.ideal) for p in params]
    assert min(s for s, _ in sup) <= 5.0 and max(s for s, _ in sup) >= 30.0
    assert any(s >= 20.0 and not ideal for s, ideal in sup)
    assert any(p.valve_spread.lohm_frac >= 0.1 and p.valve_spread.timing_frac >= 0.1 for p in params)
    assert any(p.bladder.force_z3p_n_per_mm3_psi >= 5 * d.bladder.force_z3p_n_per_mm3_psi for p in params)


def test_effective_gas_volume_and_dead_time_of_the_tube(zoo) -> None:
    # 1 m of 3 mm bore: pi/4 (3 mm)^2 (1 m) = 7.07 mL; L / c = 1 / 343 s = 2.92 ms
    params, t = zoo["tube-1m-compliant"]
    assert t["tube_volume_ml"] == pytest.approx(math.pi / 4 * 3e-3**2 * 1.0 * 1e6, rel=1e-9)
    assert t["gas_volume_ml"] == pytest.approx(params.bladder.volume_uncompressed_m3 * 1e6 + 7.0686,
                                               rel=1e-4)
    assert t["transport_delay_ms"] == pytest.approx(1e3 / 343.0, rel=1e-9)
    assert t["inlet"]["dead_time_ms"] == pytest.approx(params.inlet.pull_in_delay_s * 1e3 + 1e3 / 343.0)
    assert "1 m of tube" in t["sensors"]["pressure"]


def test_effective_inlet_lohm_with_the_supplys_droop() -> None:
    d = TwinParams()
    assert inlet_effective_lohm(d, 445.0) == 445.0  # ideal supply: the valve's own rating
    params, _ = (plants(["supply-20psig-droop"])[0].params(), None)
    lohm = inlet_effective_lohm(params, params.inlet.lohm)
    assert lohm > params.inlet.lohm  # a drooping supply passes less: a larger rating
    # definition: from the set pressure, the effective rating passes the flow the valve
    # passes from the supply the droop leaves at that flow
    e, s = params.environment, params.supply
    atm, f_t = e.atmosphere_psia, temperature_factor(e.temperature_f)
    p_set, p_b = atm + e.supply_psig, atm + 0.5 * e.supply_psig
    q = lee_flow_slpm(p_set, p_b, lohm, e.lee_k, f_t)
    m = q * kg_s_per_slpm()
    p_sup = p_set - (s.linear_pa_s_per_kg() * m + s.line_quadratic_pa_s2_per_kg2 * m * m) / PA_PER_PSI
    assert lee_flow_slpm(p_sup, p_b, params.inlet.lohm, e.lee_k, f_t) == pytest.approx(q, rel=1e-6)


def test_unknown_plant_is_refused_with_the_known_names(capsys) -> None:
    with pytest.raises(ParameterError, match="unknown plant 'nope'.*default"):
        plants(["nope"])
    assert main(["zoo", "--plants", "default,nope", "--out", "/tmp/unused"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--plants" in err


def _cells(mean: float, vrev: float) -> dict:
    return {c: {r: {"mean_N": mean, "valve_reversals_per_s": vrev, "reversals_per_s": 2 * vrev}
                for r in ("2", "4", "8", "20")} for c in ("C1", "C2", "C3", "C4")}


def test_criteria_count_cells_and_reversals() -> None:
    ctl = {"smc-paper": _cells(5.0, 9.0), "smc": _cells(4.0, 1.0), "pd": _cells(6.0, 1.0),
           "cascade": _cells(3.0, 1.0)}
    ctl["smc"]["C4"]["20"] = {"mean_N": 6.0, "valve_reversals_per_s": 4.5, "reversals_per_s": 1.0}
    c = criteria(ctl)
    assert c["smc_at_or_below_paper"] == 15 and c["smc_beats_paper_ok"]
    assert c["max_valve_reversals_per_s"]["smc"] == 4.5 > REVERSAL_LIMIT_PER_S
    assert not c["quiet_laws_ok"]  # one tuned cell above the limit is enough
    ctl["smc"]["C4"]["20"]["valve_reversals_per_s"] = 1.0
    assert criteria(ctl)["quiet_laws_ok"]  # the paper's law (9/s) is not a tuned law


def test_comparison_labels() -> None:
    assert kind_of("40 Hz PWM: bandwidth [Hz]") == CALIBRATION  # Fig. 8's 7.3 Hz, fitted
    assert kind_of("eq. 4 R^2") == CALIBRATION
    assert kind_of("eq. 7 (inlet) c") == CALIBRATION
    assert kind_of("10 Hz PWM: bandwidth [Hz]") == VALIDATION
    assert kind_of("Table 1 C4 at 20 mm/s") == VALIDATION


def test_reproduce_labels_its_comparisons(reproduced) -> None:
    out, doc, _ = reproduced
    kinds = doc["comparison_kinds"]
    assert kinds["bandwidth.40"]["kind"] == CALIBRATION and kinds["table1"]["kind"] == VALIDATION
    assert set(kinds) >= {"force_model", "flow_models", "table1"}
    page = (out / "report.html").read_text()
    assert "Table 1 (validation: held out)" in page
    row = page[page.index("40 Hz PWM: bandwidth [Hz]"):]
    assert row[:row.index("</tr>")].endswith(f"<td class='l'>{CALIBRATION}</td>")


def test_zoo_chain_on_two_plants(tmp_path) -> None:
    # CI-sized: the default twin (the chain completes, the C export agrees) and the 5 psig
    # supply plant, in a pool of two; whatever the second does is recorded, not raised
    doc = run_zoo(tmp_path, names=["default", "supply-5psig"], quick=True, jobs=2,
                  check=verify_export)
    rows = {r["plant"]: r for r in doc["plants"]}
    assert [r["plant"] for r in doc["plants"]] == ["default", "supply-5psig"]
    ok = rows["default"]
    assert ok["status"] == "ok", ok.get("error")
    # the sealed compressions on the default twin identify V0 within 2 % (docs/validation.md)
    assert ok["identified"]["gas_volume_ml"] == pytest.approx(ok["effective"]["gas_volume_ml"], rel=0.02)
    assert ok["export"]["ok"] and ok["export"]["log_replay_max_diff_pct"] < 1e-6
    for law, table in ok["controllers"].items():
        vals = [v["valve_reversals_per_s"] for row in table.values() for v in row.values()]
        assert len(vals) == 16 and all(v >= 0 and math.isfinite(v) for v in vals), law
    other = rows["supply-5psig"]
    if other["status"] == "failed":  # recorded with the refusal and its stage, not raised
        assert other["error"] and other["stage"] in ("bench", "identify", "tune", "evaluate")
    from pneuhaptic.report.zoo import format_zoo, write_zoo_page

    text = format_zoo(doc)
    assert "default" in text and "supply-5psig" in text
    assert (tmp_path / "zoo.json").exists()
    assert "supply-5psig" in write_zoo_page(doc, tmp_path).read_text()


@pytest.mark.slow  # CI runs the two-plant chain above; this one with -m slow
def test_dask_cluster_runs_the_plants_and_records_their_refusal(tmp_path) -> None:
    # the 5 psig plant (its sweep and regulated levels adapted to the supply): on a Dask
    # cluster its row is the one the local pool writes (test_zoo_chain_on_two_plants)
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        doc = run_zoo(tmp_path, names=["supply-5psig"], quick=True, scheduler=client)
    (row,) = doc["plants"]
    assert doc["jobs"] is None and doc["scheduler"]
    assert row["plant"] == "supply-5psig" and row["status"] in ("ok", "failed")
    if row["status"] == "failed":
        assert row["error"] and row["stage"] in ("bench", "identify", "tune", "evaluate")


def test_bad_scheduler_is_a_one_line_error(tmp_path, capsys) -> None:
    assert main(["zoo", "--plants", "default", "--out", str(tmp_path / "z"), "--scheduler",
                 "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("error: --scheduler='tcp://127.0.0.1:9': cannot connect")
