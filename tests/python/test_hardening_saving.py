"""Regression tests for issue 14 (hardening), the writers: saving template databases and output
files without losing user files, on a full disk, through planted links and under concurrent use.

Each test names the finding it covers. Cases that crashed or hung the process before the fix run
in a child process with a timeout (hardening_helpers.in_child), so a regression fails the test
instead of killing pytest.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import graspxfer
from graspxfer import io
from hardening_helpers import box, in_child

# ---------------------------------------------------------------------------- 8, 14: saving


def test_f8_save_keeps_user_files_and_manifest(tmp_path):
    db = tmp_path / "db"
    t = graspxfer.Template("c", "n", box(), None, [graspxfer.Grasp(np.eye(4), 0.05, "g")])
    graspxfer.TemplateDatabase([t]).save(db)
    io.write_cloud(db / "mug_scan.pcd", box(40, 1))
    m = json.loads((db / "templates.json").read_text())
    m["templates"].append({"name": "scan", "category": "c", "cloud": "mug_scan.pcd", "grasps": []})
    m["templates"].append({"name": "self", "category": "c", "cloud": "templates.json", "grasps": []})
    (db / "templates.json").write_text(json.dumps(m))
    graspxfer.TemplateDatabase([t]).save(db)
    assert (db / "mug_scan.pcd").exists()
    assert (db / "templates.json").exists()
    assert len(graspxfer.TemplateDatabase.load(db)) == 1


def test_f8_save_still_removes_its_own_stale_clouds(tmp_path):
    db = tmp_path / "db"
    a = graspxfer.Template("c", "a", box(), None, [])
    b = graspxfer.Template("c", "b", box(60, 3), None, [])
    graspxfer.TemplateDatabase([a, b]).save(db)
    graspxfer.TemplateDatabase([a]).save(db)
    assert sorted(p.name for p in db.glob("*.pcd")) == [
        json.loads((db / "templates.json").read_text())["templates"][0]["cloud"]
    ]


def test_f14_killed_save_leftovers_are_removed(tmp_path):
    db = tmp_path / "db"
    t = graspxfer.Template("c", "n", box(), None, [])
    graspxfer.TemplateDatabase([t]).save(db)
    (db / ".n-0badc0de.pcd.tmp.pcd").write_bytes(b"x")
    (db / ".n-0badc0de.pcd.tmp4242.pcd").write_bytes(b"x")
    (db / ".templates.json.tmp").write_bytes(b"{")
    # a save killed after writing its cloud: the journal names it, the manifest does not
    io.write_cloud(db / "n-0badc0de.pcd", box())
    (db / ".templates.json.pending").write_text("n-0badc0de.pcd\n")
    graspxfer.TemplateDatabase([t]).save(db)
    names = sorted(p.name for p in db.iterdir())
    assert not [n for n in names if ".tmp" in n or n.endswith(".pending")], names
    assert "n-0badc0de.pcd" not in names


def test_f14_killed_save_in_a_child_process(tmp_path):
    db = tmp_path / "db"
    t = graspxfer.Template("c", "n", box(), None, [])
    graspxfer.TemplateDatabase([t]).save(db)
    # kill a child while it saves a large database, several times
    code = f"""
import graspxfer, numpy as np, os, signal, threading
ts = [graspxfer.Template('c', 'n%d' % k, np.random.default_rng(k).uniform(-0.05, 0.05, (20000, 3)), None, [])
      for k in range(6)]
db = graspxfer.TemplateDatabase(ts)
threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGKILL)).start()
while True:
    db.save({str(db)!r})
"""
    subprocess.run([sys.executable, "-c", code], timeout=120)
    graspxfer.TemplateDatabase.load(db)  # the previous or the new database, never a broken one
    graspxfer.TemplateDatabase([t]).save(db)
    names = sorted(p.name for p in db.iterdir())
    assert len(names) == 2, names  # templates.json + one cloud


def test_f14_round_trip_is_stable(tmp_path):
    db = tmp_path / "db"
    R = graspxfer.Grasp(np.eye(4), 0.05).pose
    c, s = np.cos(0.3), np.sin(0.3)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = [0.01, 0.02, 0.03]
    t = graspxfer.Template("c", "n", box() * 1.2345678, None, [graspxfer.Grasp(T, 0.05, "g")])
    graspxfer.TemplateDatabase([t]).save(db)
    names0 = sorted(p.name for p in db.glob("*.pcd"))
    a = graspxfer.TemplateDatabase.load(db)
    assert np.array_equal(a.templates[0].grasps[0].pose, T)
    a.save(db)
    assert sorted(p.name for p in db.glob("*.pcd")) == names0
    b = graspxfer.TemplateDatabase.load(db)
    assert np.array_equal(b.templates[0].grasps[0].pose, T)
    assert np.array_equal(b.templates[0].cloud, a.templates[0].cloud)
    del R


# ---------------------------------------------------------------------------- 15: smaller ones


def test_f15_manifest_cloud_symlink_out_of_folder(tmp_path):
    db = tmp_path / "db"
    graspxfer.TemplateDatabase([graspxfer.Template("c", "n", box())]).save(db)
    io.write_cloud(tmp_path / "outside.pcd", box())
    (db / "link.pcd").symlink_to(tmp_path / "outside.pcd")
    m = json.loads((db / "templates.json").read_text())
    m["templates"][0]["cloud"] = "link.pcd"
    (db / "templates.json").write_text(json.dumps(m))
    with pytest.raises(graspxfer.ConfigError, match="inside the database folder"):
        graspxfer.TemplateDatabase.load(db)


# ---------------------------------------------------------------------------- writers: full disks and links


@pytest.fixture()
def tiny_disk(tmp_path):
    """A 64 kB tmpfs (needs root, as in CI): a disk that fills up."""
    import shutil

    d = tmp_path / "disk"
    d.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("needs root to mount a tmpfs")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(d)], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.decode(errors='replace').strip()}")
    try:
        yield d
    finally:
        subprocess.run(["umount", str(d)], capture_output=True)


def test_writers_on_a_full_disk_fail_with_a_reason_and_keep_the_old_file(tiny_disk):
    # Run in a child: before this, PCL's binary writer died of SIGBUS here.
    out = in_child(
        f"""
import graspxfer, numpy as np, os
from graspxfer import io
d = {str(tiny_disk)!r}
small = np.random.default_rng(0).uniform(-0.1, 0.1, (100, 3))
big = np.random.default_rng(1).uniform(-0.1, 0.1, (20000, 3))
mesh = io.Mesh(big, np.tile(np.arange(3, dtype=np.int32), (20000, 1)))
for name, write in [("a.pcd", lambda p, x: io.write_cloud(p, x)),
                    ("b.pcd", lambda p, x: io.write_cloud(p, x, binary=False)),
                    ("c.ply", lambda p, x: io.write_cloud(p, x)),
                    ("d.ply", lambda p, x: io.write_cloud(p, x, binary=False))]:
    p = os.path.join(d, name)
    write(p, small)
    before = open(p, "rb").read()
    try:
        write(p, big)
        print(name, "NO ERROR")
    except graspxfer.FileFormatError as e:
        same = open(p, "rb").read() == before
        print(name, "RAISED", "No space" in str(e), same, str(e)[:120])
    assert not [f for f in os.listdir(d) if ".tmp." in f], os.listdir(d)
for name in ("m.obj", "m.ply"):
    try:
        io.write_mesh(os.path.join(d, name), mesh)
        print(name, "NO ERROR")
    except graspxfer.FileFormatError as e:
        print(name, "RAISED", os.path.exists(os.path.join(d, name)), str(e)[:120])
db = graspxfer.TemplateDatabase([graspxfer.Template("c", "n", big)])
try:
    db.save(os.path.join(d, "db"))
    print("db NO ERROR")
except Exception as e:
    print("db RAISED", type(e).__name__)
print("DONE")
""",
        60,
    )
    assert "DONE" in out, out  # no SIGBUS
    for name in ("a.pcd", "b.pcd", "c.ply", "d.ply"):
        line = next(ln for ln in out.splitlines() if ln.startswith(name))
        assert "RAISED True True" in line, out  # the reason, and the old file as it was
    for name in ("m.obj", "m.ply"):
        line = next(ln for ln in out.splitlines() if ln.startswith(name))
        assert "RAISED False" in line, out  # no truncated file left
    assert "db RAISED" in out, out


def test_outputs_on_a_full_disk_keep_the_valid_file_they_replace(tiny_disk):
    from graspxfer._files import write_atomically

    cfg = graspxfer.PlannerConfig()
    p = tiny_disk / "cell.yaml"
    cfg.save(p)
    before = p.read_bytes()
    (tiny_disk / "filler").write_bytes(b"\0" * 1024)
    with pytest.raises(graspxfer.FileFormatError, match="No space left"):
        write_atomically(tiny_disk / "big.json", "x" * (200 << 10))
    assert not (tiny_disk / "big.json").exists()
    out = tiny_disk / "plan.json"
    write_atomically(out, '{"status": "ok"}\n')
    with pytest.raises(graspxfer.FileFormatError, match="No space left"):
        write_atomically(out, "y" * (200 << 10))
    assert out.read_text() == '{"status": "ok"}\n'  # the valid file, not a truncated one
    assert p.read_bytes() == before
    assert not [f for f in os.listdir(tiny_disk) if ".tmp." in f]


def test_writers_do_not_write_through_links(tmp_path):
    from graspxfer._files import write_atomically

    target = tmp_path / "outside.txt"
    target.write_text("keep")
    link = tmp_path / "plan.json"
    link.symlink_to(target)
    with pytest.raises(graspxfer.FileFormatError, match="symbolic link"):
        write_atomically(link, "{}")
    assert target.read_text() == "keep"
    cloud_link = tmp_path / "c.pcd"
    cloud_link.symlink_to(target)
    with pytest.raises(graspxfer.FileFormatError, match="symbolic link"):
        graspxfer.io.write_cloud(str(cloud_link), box())
    assert target.read_text() == "keep"


# ---------------------------------------------------------------------------- the database's own files


def test_save_never_deletes_a_file_it_did_not_write_whatever_its_name(tmp_path):
    db = tmp_path / "db"
    db.mkdir()
    # A hand-written database whose cloud is named like the ones save() generates.
    io.write_cloud(db / "mug-20240315.pcd", box())
    before = (db / "mug-20240315.pcd").read_bytes()
    (db / "templates.json").write_text(
        json.dumps(
            {
                "format": "graspxfer-templates",
                "schema_version": 1,
                "templates": [{"name": "mug", "category": "cup", "cloud": "mug-20240315.pcd", "grasps": []}],
            }
        )
    )
    d = graspxfer.TemplateDatabase.load(db)
    d.save(db)
    d.save(db)
    assert (db / "mug-20240315.pcd").read_bytes() == before
    own = json.loads((db / "templates.json").read_text())["own_clouds"]
    assert "mug-20240315.pcd" not in own and len(own) == 1
    # What save() wrote itself it still replaces: a changed cloud leaves one file of its own.
    graspxfer.TemplateDatabase([graspxfer.Template("cup", "mug", box(60, 5))]).save(db)
    assert sorted(p.name for p in db.glob("*.pcd")) == sorted(
        ["mug-20240315.pcd", *json.loads((db / "templates.json").read_text())["own_clouds"]]
    )


def test_save_does_not_write_through_links_planted_in_the_folder(tmp_path):
    t = graspxfer.Template("c", "n", box(), None, [graspxfer.Grasp(np.eye(4), 0.05, "g")])
    probe = tmp_path / "probe"
    graspxfer.TemplateDatabase([t]).save(probe)
    cloud_name = json.loads((probe / "templates.json").read_text())["templates"][0]["cloud"]
    db, outside = tmp_path / "db", tmp_path / "outside"
    db.mkdir()
    outside.mkdir()
    # Dangling links at every name a save writes or cleans up, pointing out of the folder.
    for name in [
        ".templates.json.pending",
        ".templates.json.tmp",
        "..templates.json.pending.tmp.1.0",
        f".{cloud_name}.tmp.pcd",
        cloud_name,
    ]:
        (db / name).symlink_to(outside / name.strip("."))
    graspxfer.TemplateDatabase([t]).save(db)
    assert list(outside.iterdir()) == []  # nothing created outside the folder
    loaded = graspxfer.TemplateDatabase.load(db)
    assert [x.name for x in loaded] == ["n"]
    assert (db / cloud_name).is_symlink()  # a link it did not make is left as it is, not written through
    graspxfer.TemplateDatabase([t]).save(db)
    assert list(outside.iterdir()) == []


def test_loads_during_concurrent_saves_see_the_old_or_the_new_database(tmp_path):
    db = tmp_path / "db"
    rng = np.random.default_rng(0)
    a = [graspxfer.Template("c", f"a{k}", rng.uniform(-0.05, 0.05, (3000, 3)), None, []) for k in range(3)]
    graspxfer.TemplateDatabase(a).save(db)
    saver = subprocess.Popen(
        [
            sys.executable,
            "-c",
            textwrap.dedent(f"""
        import graspxfer, numpy as np, time
        rng = np.random.default_rng(1)
        end = time.time() + 5
        k = 0
        while time.time() < end:
            k += 1
            names = ['a0', 'a1', 'a2'] if k % 2 else ['b0', 'b1']
            graspxfer.TemplateDatabase([graspxfer.Template('c', n, rng.uniform(-0.05, 0.05, (3000, 3)), None, [])
                                        for n in names]).save({str(db)!r})
    """),
        ]
    )
    seen = set()
    try:
        import time

        end = time.time() + 4.5
        while time.time() < end:
            names = tuple(t.name for t in graspxfer.TemplateDatabase.load(db))  # never an error
            assert names in {("a0", "a1", "a2"), ("b0", "b1")}, names
            seen.add(names)
    finally:
        saver.wait(60)
    assert saver.returncode == 0
    assert len(seen) == 2, seen  # both databases were seen while the saves ran


def test_a_demo_run_that_fails_leaves_no_page_of_an_earlier_run(tmp_path, monkeypatch):
    from graspxfer import batch, demo

    out = tmp_path / "report"
    out.mkdir()
    (out / "index.md").write_text("# an earlier run\n")
    (out / "index.html").write_text("<html></html>\n")

    def killed(*a, **k):
        raise RuntimeError("a worker was killed")

    monkeypatch.setattr(batch, "run_batch", killed)
    with pytest.raises(RuntimeError, match="killed"):
        demo.run_demo(n_per_category=1, report_dir=out)
    assert not (out / "index.md").exists() and not (out / "index.html").exists()
