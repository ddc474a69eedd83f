"""The artefact cache under parallel processes: an artefact is built once, and nobody reads
it half-written."""

from __future__ import annotations

import multiprocessing as mp
import os
import time
from pathlib import Path

import pytest

from framework.cache import Cache, checksum

CHUNKS = 25
CONTENT = "".join(f"{i:04d}\n" for i in range(CHUNKS)) + "end\n"


def _slow_build(log: Path):
    def build(tmp: Path) -> None:
        with open(log, "a") as fh:  # one line per build, from whichever process builds
            fh.write(f"{os.getpid()}\n")
        with open(tmp, "w") as fh:
            for i in range(CHUNKS):
                fh.write(f"{i:04d}\n")
                fh.flush()
                time.sleep(0.02)
            fh.write("end\n")

    return build


def _builder(root: str, log: str, out: str, barrier) -> None:
    barrier.wait()
    text = Cache(root).get_or_build("things", "k", ".txt", _slow_build(Path(log)), Path.read_text)
    Path(out).write_text(text)


def _reader(root: str, out: str, barrier, seconds: float) -> None:
    """Polls the artefact's path while it is built; records every incomplete read."""
    path = Cache(root).path("things", "k", ".txt")
    barrier.wait()
    bad, reads, end = [], 0, time.time() + seconds
    while time.time() < end:
        if path.is_file():
            text = path.read_text()
            reads += 1
            if text != CONTENT:
                bad.append(len(text))
        time.sleep(0.002)
    Path(out).write_text(f"{reads} {bad}")


def test_two_processes_build_an_artefact_once_and_never_read_it_half_written(tmp_path):
    ctx = mp.get_context("spawn")
    root, log = tmp_path / "cache", tmp_path / "builds.log"
    barrier = ctx.Barrier(3)
    procs = [
        ctx.Process(target=_builder, args=(str(root), str(log), str(tmp_path / f"out{i}"), barrier))
        for i in range(2)
    ]
    procs.append(
        ctx.Process(target=_reader, args=(str(root), str(tmp_path / "reader"), barrier, 2.0))
    )
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    assert len(log.read_text().splitlines()) == 1  # built exactly once
    for i in range(2):
        assert (tmp_path / f"out{i}").read_text() == CONTENT  # both got the whole artefact
    reads, bad = (tmp_path / "reader").read_text().split(" ", 1)
    assert int(reads) > 0 and bad == "[]"  # the reader saw it, and never half of it
    leftovers = [p.name for p in (root / "things").iterdir()]
    assert sorted(leftovers) == ["k.txt", "k.txt.lock", "k.txt.sha256"]  # no temporary files


def test_a_failed_build_leaves_nothing_and_the_next_call_builds(tmp_path):
    cache = Cache(tmp_path)

    def broken(tmp: Path) -> None:
        tmp.write_text("half")
        raise RuntimeError("interrupted build")

    with pytest.raises(RuntimeError):
        cache.get_or_build("things", "k", ".txt", broken, Path.read_text)
    assert not cache.path("things", "k", ".txt").exists()
    assert [p.name for p in (tmp_path / "things").iterdir()] == ["k.txt.lock"]
    text = cache.get_or_build("things", "k", ".txt", lambda t: t.write_text("ok"), Path.read_text)
    assert text == "ok"


def _teach_worker(root: str, log: str, out: str, barrier) -> None:
    import framework.teach_in as views
    from framework.rig import Rig
    from framework.schema import validate

    simulator = {"name": "globe", "lat_step_deg": 90.0, "lon_step_deg": 90.0, "width": 160}
    simulator["height"] = 120
    cfg = validate({"simulator": simulator, "cache_dir": root, "workers": 1})
    original = views.teach_view

    def counted(sim, extractor, matcher, view, *args, **kwargs):
        with open(log, "a") as fh:
            fh.write(f"{view.id}\n")
        return original(sim, extractor, matcher, view, *args, **kwargs)

    views.teach_view = counted
    with Rig.build(cfg) as rig:
        grid = rig.sim.reference_grid()
        barrier.wait()
        paths = views.teach_paths(rig, grid, Cache(root), workers=1)
        loaded = [views.load_view(p).id for p in paths.values()]
    Path(out).write_text(" ".join(loaded))


def test_two_jobs_teaching_the_same_grid_teach_each_view_once(tmp_path):
    ctx = mp.get_context("spawn")
    root, log = tmp_path / "cache", tmp_path / "taught.log"
    barrier = ctx.Barrier(2)
    outs = [tmp_path / f"views{i}" for i in range(2)]
    procs = [
        ctx.Process(target=_teach_worker, args=(str(root), str(log), str(out), barrier))
        for out in outs
    ]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
        assert p.exitcode == 0
    taught = log.read_text().split()
    assert len(taught) == len(set(taught)) == 6  # 2 poles + 4 on the equator, each once
    for out in outs:
        assert sorted(out.read_text().split()) == sorted(taught)


def _npz_build(tmp: Path) -> None:
    import numpy as np

    with open(tmp, "wb") as fh:
        np.savez(fh, format=1, values=np.arange(1000))


def _npz_load(path: Path):
    import numpy as np

    with np.load(path) as z:
        if int(z["format"]) != 1:
            raise ValueError(f"{path}: format {int(z['format'])}, expected 1")
        return z["values"].sum()


@pytest.mark.parametrize("checked", [True, False], ids=["checksum", "no checksum"])
@pytest.mark.parametrize("damage", ["truncated", "garbled", "empty", "format 99"])
def test_a_corrupt_or_foreign_artefact_is_rebuilt_with_one_warning(
    tmp_path, caplog, damage, checked
):
    """Found by its checksum, or (an artefact from before checksums) by its loader."""
    import numpy as np

    cache = Cache(tmp_path)
    assert cache.get_or_build("things", "k", ".npz", _npz_build, _npz_load) == 499500
    path = cache.path("things", "k", ".npz")
    if not checked:
        path.with_name(path.name + ".sha256").unlink()
    data = path.read_bytes()
    if damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "garbled":
        middle = len(data) // 2
        path.write_bytes(data[:middle] + os.urandom(64) + data[middle + 64 :])
    elif damage == "empty":
        path.write_bytes(b"")
    else:
        with open(path, "wb") as fh:
            np.savez(fh, format=99, values=np.arange(3))
    with caplog.at_level("WARNING", logger="framework.cache"):
        assert cache.get_or_build("things", "k", ".npz", _npz_build, _npz_load) == 499500
    warnings = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
    assert len(warnings) == 1 and str(path) in warnings[0] and "rebuilding" in warnings[0]
    # the next run trusts the rebuilt file, silently
    caplog.clear()
    assert cache.get_or_build("things", "k", ".npz", _npz_build, _npz_load) == 499500
    assert not caplog.records


def test_a_valid_foreign_file_over_an_artefact_is_rebuilt(tmp_path, caplog):
    """A file that loads, but is not what was built (another picture copied over a cached
    texture): its checksum disagrees, one warning, the artefact is built again."""
    import numpy as np

    built = []

    def build(tmp):
        built.append(1)
        _npz_build(tmp)

    cache = Cache(tmp_path)
    assert cache.get_or_build("things", "k", ".npz", build, _npz_load) == 499500
    path = cache.path("things", "k", ".npz")
    with open(path, "wb") as fh:  # loads fine, other values
        np.savez(fh, format=1, values=np.arange(10))
    with caplog.at_level("WARNING", logger="framework.cache"):
        assert cache.get_or_build("things", "k", ".npz", build, _npz_load) == 499500
    assert len(built) == 2 and "checksum" in caplog.records[0].getMessage()


def test_an_artefact_without_a_checksum_is_rebuilt(tmp_path, caplog):
    """Left by a version that kept no checksums, or put there by hand: nothing says its bytes
    are what was built, so it is built again (one warning), and has a checksum then."""
    built = []

    def build(tmp):
        built.append(1)
        _npz_build(tmp)

    cache = Cache(tmp_path)
    path = cache.path("things", "k", ".npz")
    path.parent.mkdir(parents=True)
    _npz_build(path)
    with caplog.at_level("WARNING", logger="framework.cache"):
        assert cache.get_or_build("things", "k", ".npz", build, _npz_load) == 499500
    assert built == [1] and "has no checksum" in caplog.text
    stored = path.with_name(path.name + ".sha256")
    assert stored.read_text().strip() == checksum(path)


def test_a_directory_where_an_artefact_belongs_is_one_line_and_kept(tmp_path):
    from framework.errors import UserError

    cache = Cache(tmp_path)
    path = cache.path("things", "k", ".npz")
    (path / "mine").mkdir(parents=True)
    with pytest.raises(UserError) as err:
        cache.get_or_build("things", "k", ".npz", _npz_build, _npz_load)
    assert str(err.value) == (
        f"cache_dir: {path} is a directory where the cache keeps a file; allowed: a file, or "
        "nothing there (remove it and the cache rebuilds the file)"
    )
    assert (path / "mine").is_dir()


@pytest.mark.parametrize("slot", [".npz.lock", ".npz.sha256", "folder"])
def test_a_directory_for_the_lock_or_checksum_or_a_file_for_the_folder_is_one_line(tmp_path, slot):
    from framework.errors import UserError

    cache = Cache(tmp_path)
    path = cache.path("things", "k", ".npz")
    if slot == "folder":
        path.parent.write_text("mine")  # a file where the cache keeps the directory
        expected = f"cache_dir: {path.parent} is a file where the cache keeps a directory"
    else:
        (path.parent / f"k{slot}" / "mine").mkdir(parents=True)
        expected = f"cache_dir: {path.parent / f'k{slot}'} is a directory where the cache"
    with pytest.raises(UserError) as err:
        cache.get_or_build("things", "k", ".npz", _npz_build, _npz_load)
    assert str(err.value).startswith(expected), err.value
    assert (path.parent.read_text() == "mine") if slot == "folder" else path.parent.is_dir()


def test_a_killed_writers_temporary_files_are_removed_when_the_artefact_is_built(tmp_path):
    cache = Cache(tmp_path)
    leftover = tmp_path / "things" / ".k.npz.abc123.npz"
    leftover.parent.mkdir(parents=True)
    leftover.write_bytes(b"")
    cache.get_or_build("things", "k", ".npz", _npz_build, _npz_load)
    assert not leftover.exists()


def test_a_truncated_view_is_taught_again(tmp_path):
    from conftest import compose_config

    from framework.rig import Rig
    from framework.schema import validate
    from framework.teach_in import teach, teach_paths

    cfg = validate(compose_config(["+experiment=sphere_local", f"cache_dir={tmp_path}"]))
    with Rig.build(cfg) as rig:
        gv = rig.sim.reference_grid()[20]
        (path,) = teach_paths(rig, [gv], Cache(tmp_path)).values()
        good = path.read_bytes()
        path.write_bytes(good[: len(good) // 3])
        view = teach(rig, [gv], Cache(tmp_path))[gv.id]
    assert len(view.features) > 50 and path.read_bytes() == good  # taught the same again


def test_a_directory_where_a_view_belongs_is_one_line_and_kept(tmp_path):
    from conftest import compose_config

    from framework.errors import UserError
    from framework.rig import Rig
    from framework.schema import validate
    from framework.teach_in import teach, teach_paths

    cfg = validate(compose_config(["+experiment=sphere_local", f"cache_dir={tmp_path}"]))
    with Rig.build(cfg) as rig:
        gv = rig.sim.reference_grid()[20]
        (path,) = teach_paths(rig, [gv], Cache(tmp_path)).values()
        path.unlink()
        path.with_name(path.name + ".sha256").unlink()
        (path / "mine").mkdir(parents=True)
        with pytest.raises(UserError, match="is a directory where the cache keeps a file"):
            teach(rig, [gv], Cache(tmp_path))
    assert (path / "mine").is_dir()


def test_another_views_file_over_a_cached_view_is_taught_again(tmp_path):
    """A valid view file, but not this view's (copied over it): its checksum disagrees."""
    from conftest import compose_config

    from framework.rig import Rig
    from framework.schema import validate
    from framework.teach_in import teach, teach_paths

    cfg = validate(compose_config(["+experiment=sphere_local", f"cache_dir={tmp_path}"]))
    with Rig.build(cfg) as rig:
        a, b = rig.sim.reference_grid()[20:22]
        paths = teach_paths(rig, [a, b], Cache(tmp_path))
        good = paths[a.id].read_bytes()
        paths[a.id].write_bytes(paths[b.id].read_bytes())
        view = teach(rig, [a], Cache(tmp_path))[a.id]
    assert view.id == a.id and paths[a.id].read_bytes() == good


def test_training_starts_of_another_layout_are_a_miss(tmp_path):
    """The review's case 72: a ``.starts.json`` that parses but is not a list of starts (a
    foreign or future layout) is rebuilt, not a traceback in the training."""
    import json

    from framework.dataset import read_starts

    good = [{"run": 0, "pose": None, "target": None, "e0": None}]
    for foreign in ({"version": 99, "starts": []}, [{"run": 0}], ["x"]):
        path = tmp_path / "s.starts.json"
        path.write_text(json.dumps(foreign))
        with pytest.raises(ValueError, match="not a list of training starts"):
            read_starts(path)
    path.write_text(json.dumps(good))
    assert read_starts(path) == good
    cache = Cache(tmp_path)
    target = cache.path("datasets", "k", ".starts.json")
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(json.dumps({"version": 99, "starts": []}))
    built = cache.get_or_build(
        "datasets", "k", ".starts.json", lambda t: t.write_text(json.dumps(good)), read_starts
    )
    assert built == good


def test_a_texture_edited_in_place_is_a_new_scene(tmp_path):
    import cv2
    import numpy as np
    from conftest import compose_config

    from framework.rig import Rig
    from framework.schema import validate

    texture = tmp_path / "mine.png"
    rng = np.random.default_rng(0)
    cv2.imwrite(str(texture), rng.integers(0, 255, (64, 128, 3), dtype=np.uint8))
    overrides = [
        "+experiment=sphere_local",
        f"cache_dir={tmp_path}",
        f"simulator.texture={texture}",
    ]
    keys = []
    for _ in range(2):
        with Rig.build(validate(compose_config(overrides))) as rig:
            keys.append(rig.view_key())
        cv2.imwrite(str(texture), rng.integers(0, 255, (64, 128, 3), dtype=np.uint8))
    assert keys[0] != keys[1]  # same path, other pixels: nothing taught on the old one is used


def test_a_cache_that_cannot_take_a_new_file_is_one_line(tmp_path, monkeypatch):
    import errno

    import framework.cache as cache_module
    from framework.errors import UserError

    def full(path, write):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(cache_module, "atomic_write", full)
    with pytest.raises(UserError, match=r"cache_dir: cannot write .*No space left on device"):
        Cache(tmp_path).get_or_build("things", "k", ".npz", _npz_build, _npz_load)
    assert not list((tmp_path / "things").glob("k.npz"))


def test_an_image_the_disk_does_not_take_is_one_line(tmp_path, monkeypatch):
    """The review's case 88: cv2.imwrite only returns False on a full disk (an OSError without
    an errno then was a traceback); images are encoded in memory and written by Python."""
    import errno

    import numpy as np

    from framework.cache import read_image, write_image
    from framework.errors import UserError

    image = np.zeros((8, 16, 3), np.uint8)
    cache = Cache(tmp_path)
    built = cache.get_or_build("textures", "t", ".png", lambda p: write_image(p, image), read_image)
    assert read_image(built) == built

    def full(self, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_bytes", full)
    with pytest.raises(UserError, match=r"^cache_dir: cannot write .*No space left on device"):
        cache.get_or_build("textures", "u", ".png", lambda p: write_image(p, image), read_image)


def _holder(lock_path: str, held, seconds: float) -> None:
    from filelock import FileLock

    with FileLock(lock_path):
        held.set()
        time.sleep(seconds)


def test_a_wait_on_another_process_lock_is_said_once(tmp_path, monkeypatch, caplog):
    """A lock another process holds (building the artefact, or left by a killed one on a
    file system that keeps it) is waited on, with one warning naming the file: no silent
    hang. The artefact is built once the lock is free."""
    import framework.cache as cache_module

    monkeypatch.setattr(cache_module, "NOTICE_AFTER_S", 0.1)
    cache = Cache(tmp_path)
    path = cache.path("things", "k", ".txt")
    path.parent.mkdir(parents=True)
    ctx = mp.get_context("spawn")
    held = ctx.Event()
    holder = ctx.Process(target=_holder, args=(str(path) + ".lock", held, 1.0))
    holder.start()
    assert held.wait(30)
    with caplog.at_level("WARNING", logger="framework.cache"):
        got = cache.get_or_build(
            "things", "k", ".txt", lambda p: p.write_text(CONTENT), lambda p: p.read_text()
        )
    holder.join(30)
    assert got == CONTENT
    waits = [r.getMessage() for r in caplog.records if "waiting for" in r.getMessage()]
    assert len(waits) == 1 and str(path) in waits[0]
