"""The on-disk embedding cache is a speed-up only: a damaged one is rebuilt, never fatal.

No transformer is loaded: ``_encode`` is replaced by a deterministic stand-in, so these tests
exercise only the cache's reading and writing.
"""

from __future__ import annotations

import io
import warnings
import zlib

import numpy as np
import pytest
from mopor_maniskill.policies.uodm.encoder import (
    EmbeddingCacheWarning,
    TextEncoder,
    _read_cache_file,
)

DIM = 384


def fake_vectors(texts):
    return np.stack([np.random.default_rng(zlib.crc32(t.encode())).standard_normal(DIM).astype(np.float32)
                     for t in texts])


@pytest.fixture
def no_model(monkeypatch):
    calls = []

    def encode(self, texts):
        calls.append(list(texts))
        return fake_vectors(texts)

    monkeypatch.setattr(TextEncoder, "_encode", encode)
    return calls


def cache_file(tmp_path):
    return tmp_path / f"emb-{TextEncoder(cache_dir=None).fingerprint}.npz"


def good_cache_bytes(texts):
    buf = io.BytesIO()
    np.savez(buf, texts=np.array(texts, dtype=str), vectors=fake_vectors(texts))
    return buf.getvalue()


DAMAGED = {
    "truncated": lambda: good_cache_bytes(["mug", "sink in the kitchen"])[:200],
    "empty": lambda: b"",
    "text": lambda: b"not a cache\n",
    "other keys": lambda: _npz(foo=np.ones(3)),
    "unpaired": lambda: _npz(texts=np.array(["a", "b"]), vectors=np.ones((3, DIM), np.float32)),
    "wrong width": lambda: _npz(texts=np.array(["a"]), vectors=np.ones((1, 7), np.float32)),
    "bare npy": lambda: _npy(np.ones(3)),
}


def _npz(**arrays):
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _npy(arr):
    buf = io.BytesIO()
    np.save(buf, arr)
    return buf.getvalue()


@pytest.mark.parametrize("damage", sorted(DAMAGED))
def test_damaged_cache_warns_naming_the_file_and_is_rebuilt(tmp_path, no_model, damage):
    path = cache_file(tmp_path)
    path.write_bytes(DAMAGED[damage]())
    with pytest.warns(EmbeddingCacheWarning) as rec:
        enc = TextEncoder(cache_dir=tmp_path)
    assert len(rec) == 1 and str(path) in str(rec[0].message)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # one warning per encoder: rewriting the file adds none
        got = enc.embed(["mug", "sink in the kitchen"])
    np.testing.assert_array_equal(got, fake_vectors(["mug", "sink in the kitchen"]))
    # the rebuilt file serves a fresh encoder, silently and without the model
    no_model.clear()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = TextEncoder(cache_dir=tmp_path).embed(["sink in the kitchen", "mug"])
    assert no_model == []
    np.testing.assert_array_equal(again, got[::-1])


def test_good_cache_is_read_without_a_warning_or_the_model(tmp_path, no_model):
    cache_file(tmp_path).write_bytes(good_cache_bytes(["mug"]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = TextEncoder(cache_dir=tmp_path).embed(["mug"])
    assert no_model == []
    np.testing.assert_array_equal(got, fake_vectors(["mug"]))


def test_cache_write_is_atomic_and_leaves_no_temp_file(tmp_path, no_model, monkeypatch):
    enc = TextEncoder(cache_dir=tmp_path)
    enc.embed(["mug"])
    before = cache_file(tmp_path).read_bytes()

    def broken_savez(f, **_):
        f.write(b"half a zip")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez", broken_savez)
    with pytest.warns(EmbeddingCacheWarning):
        got = enc.embed(["plate"])  # the write fails: the vector is still returned
    np.testing.assert_array_equal(got, fake_vectors(["plate"]))
    assert cache_file(tmp_path).read_bytes() == before  # the old cache is untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == [cache_file(tmp_path).name]


def test_unwritable_cache_folder_only_warns(tmp_path, no_model):
    blocker = tmp_path / "cache"
    blocker.write_text("a regular file where the cache folder should be")
    enc = TextEncoder(cache_dir=blocker)
    with pytest.warns(EmbeddingCacheWarning):
        got = enc.embed(["mug"])
    np.testing.assert_array_equal(got, fake_vectors(["mug"]))


def test_uodm_search_model_loads_over_a_truncated_default_cache(tmp_path, no_model, monkeypatch):
    # what the `ours` search does in every episode: UODM.load() with the default disk cache
    from mopor_maniskill.policies.uodm.model import UODM, ReceptacleCandidate

    monkeypatch.setenv("MOPOR_CACHE_DIR", str(tmp_path))
    path = cache_file(tmp_path / "uodm")
    path.parent.mkdir()
    path.write_bytes(good_cache_bytes(["mug", "sink in the kitchen"])[:300])
    with pytest.warns(EmbeddingCacheWarning):
        model = UODM.load()
    ranked = model.rank_receptacles("mug", [ReceptacleCandidate("kitchen", "sink", "r1"),
                                            ReceptacleCandidate("bedroom", "bed", "r2")])
    assert sorted(r for r, _ in ranked) == ["r1", "r2"]
    texts, _ = _read_cache_file(path)  # the rebuilt cache reads back
    assert "mug" in texts
