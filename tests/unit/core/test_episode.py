"""EpisodeSpec: exact JSON round trip and clear errors on bad input."""

import json

import pytest

from mopor_maniskill.core.default_episode import default_episode
from mopor_maniskill.core.episode import (
    SCHEMA,
    EpisodeSpec,
    EpisodeSpecError,
    load_episode,
    save_episode,
)


@pytest.fixture(scope="module")
def spec():
    return default_episode(3, n_rooms=4, n_objects=10)


def test_json_round_trip_is_exact(spec, tmp_path):
    p = save_episode(spec, tmp_path / "e.json")
    again = load_episode(p)
    assert again == spec
    assert again.to_json() == spec.to_json()
    assert json.loads(p.read_text())["schema"] == SCHEMA


def test_same_seed_same_bytes():
    assert default_episode(5).to_json() == default_episode(5).to_json()
    assert default_episode(5).to_json() != default_episode(6).to_json()


def _mutated(spec, fn):
    d = json.loads(spec.to_json())
    fn(d)
    return json.dumps(d)


def test_wrong_type_names_file_and_field(spec, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(_mutated(spec, lambda d: d["objects"][2]["goal"].__setitem__("position", [1, "x", 3])))
    with pytest.raises(EpisodeSpecError) as e:
        load_episode(bad)
    msg = str(e.value)
    assert str(bad) in msg and "objects[2].goal.position[1]" in msg and "number" in msg


def test_missing_field_and_unknown_field(spec):
    with pytest.raises(EpisodeSpecError, match=r"agent_start.*required"):
        EpisodeSpec.from_json(_mutated(spec, lambda d: d.pop("agent_start")), "x.json")
    with pytest.raises(EpisodeSpecError, match=r"tags.n_cats"):
        EpisodeSpec.from_json(_mutated(spec, lambda d: d["tags"].__setitem__("n_cats", 1)), "x.json")


def test_bad_schema_and_bad_json(spec):
    with pytest.raises(EpisodeSpecError, match="schema"):
        EpisodeSpec.from_json(_mutated(spec, lambda d: d.__setitem__("schema", "mopor-episode/0")), "x.json")
    with pytest.raises(EpisodeSpecError, match="valid JSON"):
        EpisodeSpec.from_json("{not json", "broken.json")
    with pytest.raises(EpisodeSpecError, match="readable file"):
        load_episode("/nonexistent/episode.json")


def test_bad_reference_is_rejected(spec):
    text = _mutated(spec, lambda d: d["objects"][0]["current"].__setitem__("receptacle_id", "nowhere"))
    with pytest.raises(EpisodeSpecError, match="nowhere"):
        EpisodeSpec.from_json(text, "x.json")


def test_literal_room_type_checked(spec):
    text = _mutated(spec, lambda d: d["layout"]["rooms"][0].__setitem__("type", "garage"))
    with pytest.raises(EpisodeSpecError, match=r"layout.rooms\[0\].type"):
        EpisodeSpec.from_json(text, "x.json")


def test_fo_objects_sit_on_enclosed_surfaces(spec):
    for o in spec.objects:
        surf = spec.receptacle(o.current.receptacle_id).surface(o.current.surface_id)
        assert o.starts_inside_closed == surf.enclosed == (o.observability == "fo")
