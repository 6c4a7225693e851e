"""The [dem] table: defaults, resolution against the manifest, errors naming file and field."""
import pytest
from replicate.support import manifest

from pipeline.errors import InputError
from pipeline.replicate.config import DemConfig, dem_config, replicate_d_max
from pipeline.replicate.stage import campaign_origin


def test_defaults_resolve_against_the_manifest():
    config = dem_config(manifest(width_m=0.2, barrier_x_m=2.5))
    assert config.width_m == 0.2  # the flume width: side walls, no periodic slice
    assert config.depth_station_x_m == pytest.approx(2.3)  # barrier x - 0.2 m without a video
    assert (config.scale, config.youngs_modulus_pa, config.duration_s, config.record_hz) == (1.0, 5e7, 2.0, 1000.0)
    with_video = manifest(width_m=0.2, barrier_x_m=2.5)
    with_video["video"] = {"depth_station_x_m": 2.1}
    assert dem_config(with_video).depth_station_x_m == 2.1
    assert DemConfig.from_dict(config.to_dict()) == config


def test_scale_coarse_grains_by_the_cube_root():
    assert replicate_d_max(0.01, 0.125) == pytest.approx(0.02)  # count / 8 -> diameter x 2
    assert dem_config(manifest(width_m=0.2), scale=0.5).scale == 0.5  # --scale wins


@pytest.mark.parametrize(("table", "field", "words"), [
    ({"scale": 0}, "dem.scale", "> 0"),
    ({"scale": 1.5}, "dem.scale", "<= 1"),
    ({"restitution": 0}, "dem.restitution", "> 0"),
    ({"friction": -0.1}, "dem.friction", ">= 0"),
    ({"rolling_friction": -0.3}, "dem.rolling_friction", ">= 0"),
    ({"rolling_friction": float("nan")}, "dem.rolling_friction", "finite"),
    ({"seed": 1.5}, "dem.seed", "integer"),
    ({"duration_s": True}, "dem.duration_s", "number"),
    ({"width_m": 0.03}, "dem.width_m", "fewer than 4 grains"),
    ({"width_m": 0.3}, "dem.width_m", "wider than the flume"),
    ({"release_height_m": 0.015}, "dem.release_height_m", "fewer than 2 grains"),
    ({"depth_station_x_m": 0.45}, "dem.depth_station_x_m", "between"),
    ({"colour": "red"}, "dem.colour", "unknown field"),
    ({"approach": "dam break"}, "dem.approach", "one of 'inflow', 'release'"),
    ({"approach": "inflow", "inlet_offset_m": 0.005}, "dem.inlet_offset_m", "more than one grain"),
    ({"replicas": 2.5}, "dem.replicas", "integer"),
    ({"replicas": 0}, "dem.replicas", ">= 1"),
    ({"feed_s": 0}, "dem.feed_s", "> 0"),
    ({"head_slope_deg": 95}, "dem.head_slope_deg", "<= 90"),
])
def test_bad_values_name_the_file_and_the_field(table, field, words):
    with pytest.raises(InputError) as err:
        dem_config(manifest(width_m=0.2, barrier_x_m=0.4, dem=table), file="R1/run.toml")
    assert err.value.file == "R1/run.toml" and err.value.field == field
    assert words in err.value.message
    assert str(err.value).startswith(f"R1/run.toml: {field}: ")


def test_coarse_graining_too_far_for_the_width_names_the_scale():
    with pytest.raises(InputError) as err:
        dem_config(manifest(width_m=0.05), scale=0.01)  # Dmax 0.01 -> 0.046 m: one grain across
    assert err.value.field == "dem.scale" and "coarse-grained by scale 0.01" in err.value.message


def test_a_slit_dam_slice_holds_whole_periods():
    # w = 0.2, one slit b = 0.05: posts of 0.075 m, period 0.125 m; 0.1 m rounds to one period
    slit = manifest(width_m=0.2, barrier="slit", slit_width_m=0.05, n_slits=1, dem={"width_m": 0.1})
    assert dem_config(slit).width_m == pytest.approx(0.125)
    # two slits b = 0.02: posts of 0.16/3 m, period 0.0733 m; 0.13 m -> 2 periods, 0.19 m -> the
    # flume (3 periods would be wider than w = 3 posts + 2 slits)
    two = manifest(width_m=0.2, barrier="slit", slit_width_m=0.02, n_slits=2, dem={"width_m": 0.13})
    assert dem_config(two).width_m == pytest.approx(2 * (0.16 / 3 + 0.02))
    two["dem"]["width_m"] = 0.19
    assert dem_config(two).width_m == pytest.approx(0.2)


def test_a_campaign_default_is_named_as_the_campaign_file():
    text = ("# --- campaign.toml ---\nschema = \"flume-campaign/1\"\n[dem]\nscale = 0.5\n"
            "# --- R1/run.toml ---\nrun_id = \"R1\"\n[dem]\nseed = 3\n")
    origin = campaign_origin(text, "R1")
    assert origin("dem.scale") == "campaign.toml"
    assert origin("dem.seed") == "R1/run.toml" and origin("dem.width_m") == "R1/run.toml"
    assert campaign_origin("run_id = \"R1\"\n", "R1")("dem.scale") == "R1/run.toml"
