"""The model step (:mod:`pipeline.analytical.campaign_fit`): campaign constants, the fit, the
file it writes only on change, and its errors."""
from __future__ import annotations

import numpy as np
import pytest
from analytical.synthetic_results import TRUE_ALPHA_U, make_results

from pipeline.analytical.campaign_fit import (
    ModelSettings,
    campaign_model_settings,
    fit_campaign,
)
from pipeline.analytical.momentum import momentum_runup
from pipeline.errors import InputError, ManifestError


def _out(tmp_path, results):
    out = tmp_path / "out"
    out.mkdir()
    results.to_csv(out / "results.csv", index=False)
    return out


def test_campaign_constants_come_from_the_model_table(tmp_path):
    (tmp_path / "campaign.toml").write_text('schema = "flume-campaign/1"\n[model]\nearth_pressure_k = 2.5\n'
                                            "density_ratio = 1.1\nfit_k = true\n")
    settings = campaign_model_settings(tmp_path)
    assert (settings.earth_pressure_k, settings.density_ratio, settings.fit_k) == (2.5, 1.1, True)
    assert settings.source == "campaign.toml [model]"
    (tmp_path / "campaign.toml").write_text('schema = "flume-campaign/1"\n')
    assert campaign_model_settings(tmp_path) == ModelSettings()
    (tmp_path / "campaign.toml").unlink()
    assert campaign_model_settings(tmp_path) == ModelSettings()


@pytest.mark.parametrize("table, field", [("earth_pressure_k = 0.0", "model.earth_pressure_k"),
                                          ("earth_pressure_k = nan", "model.earth_pressure_k"),
                                          ("kk = 1.0", "model")])
def test_a_bad_model_table_names_campaign_toml_and_the_field(tmp_path, table, field):
    (tmp_path / "campaign.toml").write_text(f'schema = "flume-campaign/1"\n[model]\n{table}\n')
    with pytest.raises(ManifestError) as info:
        campaign_model_settings(tmp_path)
    assert "campaign.toml" in str(info.value) and field in str(info.value)


def test_the_model_table_is_not_merged_into_the_runs(tmp_path):
    from pipeline.manifest import load_campaign_defaults

    (tmp_path / "campaign.toml").write_text('schema = "flume-campaign/1"\n[model]\nearth_pressure_k = 3.0\n')
    defaults, _ = load_campaign_defaults(tmp_path)
    assert "model" not in defaults  # a run's manifest has no [model]: its schema would refuse it


def test_the_fit_at_the_campaigns_k_recovers_alpha_u_and_writes_only_on_change(tmp_path):
    results = make_results()
    fr, b = results["froude"].to_numpy(), results["B"].to_numpy()
    results["shock_depth_ratio"] = momentum_runup(fr, b, TRUE_ALPHA_U, k=3.0)
    out = _out(tmp_path, results)
    first = fit_campaign(out, ModelSettings(earth_pressure_k=3.0))
    assert first.fit.alpha_u == pytest.approx(TRUE_ALPHA_U, abs=1e-6) and first.k == 3.0
    assert first.written and first.n_runs == len(results)
    assert any("check-dam run(s)" in line for line in first.lines)
    mtime = first.path.stat().st_mtime_ns
    again = fit_campaign(out, ModelSettings(earth_pressure_k=3.0))
    assert not again.written and again.path.stat().st_mtime_ns == mtime
    wrong_k = fit_campaign(out, ModelSettings())  # k = 1: a worse fit, a new comparison.csv
    assert wrong_k.written and abs(wrong_k.fit.alpha_u - TRUE_ALPHA_U) > 0.05
    both = fit_campaign(out, ModelSettings(fit_k=True))
    assert both.k == pytest.approx(3.0, rel=1e-4) and both.alpha_u == pytest.approx(TRUE_ALPHA_U, abs=1e-4)


def test_a_given_alpha_u_is_used_without_a_fit(tmp_path):
    results = make_results()
    results["shock_depth_ratio"] = np.nan
    result = fit_campaign(_out(tmp_path, results), alpha_u=0.4)
    assert result.fit is None and result.alpha_u == 0.4
    assert "given, not fitted" in result.lines[0]


def test_nothing_to_fit_is_an_input_error_naming_results_csv(tmp_path):
    with pytest.raises(InputError, match="results.csv.*pipeline reduce"):
        fit_campaign(tmp_path)
    out = _out(tmp_path, make_results().drop(columns=["shock_depth_ratio"]))
    with pytest.raises(InputError) as info:
        fit_campaign(out)
    assert info.value.field == "shock_depth_ratio" and not (out / "comparison.csv").exists()
