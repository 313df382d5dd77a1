"""`uvtool batch` and uvtool.batch.run: inputs, steps parsed by the commands themselves,
isolation of crashes, time-outs and memory, resumption after SIGKILL, results and summary."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import jsonschema
import pytest

import crashers
from uvtool.batch import BatchUsageError, find_assets, parse_steps, run
from uvtool.errors import UVToolError
from uvtool.schemas import load_schema

from conftest import DATA, ROOT, VENDORED_CORPUS

QUICK = "project cubemap; analyze --resolution 64"


@pytest.fixture
def library(tmp_path):
    """Two spot.obj in different folders (their outputs must not clobber), fuze with its
    MTL and texture, a zero-area face, and a garbage file."""
    lib = tmp_path / "lib"
    (lib / "a").mkdir(parents=True)
    (lib / "b").mkdir()
    shutil.copy(DATA / "spot.obj", lib / "a" / "spot.obj")
    shutil.copy(DATA / "spot.obj", lib / "b" / "spot.obj")
    for name in ("fuze.obj", "fuze.obj.mtl", "fuze_uv.jpg", "zero_area_face.obj"):
        shutil.copy(VENDORED_CORPUS / name, lib / "b" / name)
    (lib / "b" / "garbage.obj").write_bytes(b"\x00\x01 not a mesh")
    return lib


def records(outdir):
    return [json.loads(line) for line in (Path(outdir) / "results.jsonl").read_text().splitlines()]


def validate(outdir):
    rec_schema = jsonschema.Draft202012Validator(load_schema("batch-record"))
    for rec in records(outdir):
        rec_schema.validate(rec)
    jsonschema.validate(json.loads((Path(outdir) / "summary.json").read_text()), load_schema("batch"))


def test_steps_are_parsed_by_the_commands_themselves():
    a = parse_steps("unwrap auto --padding 4; analyze --resolution 2048; bake --source marble --resolution 512")
    b = parse_steps("unwrap auto --padding=4 ;analyze --resolution=2048; bake --source=marble --resolution 512;")
    assert [s.canonical for s in a] == [s.canonical for s in b]
    assert [s.label for s in parse_steps("bake --source marble; bake --source noise")] == ["bake", "bake-2"]
    for bad, words in [("unwrap auto --paddin 4", "No such option"), ("unwrap lsm", "lsm"), ("frobnicate", "unknown step"),
                       ("bake --source nosuch", "nosuch"), ("analyze -o x.json", "set by the batch"), ("", "no steps")]:
        with pytest.raises(BatchUsageError, match=words):
            parse_steps(bad)


def test_recipe_file(tmp_path):
    recipe = tmp_path / "r.toml"
    recipe.write_text('steps = ["unwrap auto --padding 4", "analyze"]\n')
    from uvtool.batch import load_recipe

    assert [s.name for s in load_recipe(str(recipe))] == ["unwrap", "analyze"]
    recipe.write_text('step = ["unwrap auto"]\n')
    with pytest.raises(BatchUsageError, match="steps"):
        load_recipe(str(recipe))


def test_inputs_folders_globs_lists_and_duplicates(library, tmp_path):
    listing = tmp_path / "list.txt"
    listing.write_text(f"{library / 'a' / 'spot.obj'}\n# a comment\n\n")
    with pytest.warns(UserWarning, match="already in the batch"):
        assets = find_assets([str(library), str(library / "b" / "*.obj"), f"@{listing}"])
    rels = sorted(a.rel for a in assets)
    assert rels == ["a/spot.obj", "b/fuze.obj", "b/garbage.obj", "b/spot.obj", "b/zero_area_face.obj"]
    (tmp_path / "empty").mkdir()
    with pytest.raises(UVToolError, match="no mesh files"), pytest.warns(UserWarning, match="no mesh files"):
        find_assets([str(tmp_path / "empty")])
    with pytest.raises(UVToolError, match="no such file"):
        find_assets([str(tmp_path / "missing.obj")])
    assert [a.rel for a in find_assets(["-"], stdin=[str(library / "a" / "spot.obj") + "\n"])] == ["spot.obj"]


def test_a_bad_asset_fails_alone_and_outputs_mirror_the_inputs(library, tmp_path):
    out = tmp_path / "out"
    recs = list(run([str(library)], QUICK, str(out), jobs=2))
    by = {os.path.relpath(r["input"], library): r for r in recs}
    assert by["b/garbage.obj"]["status"] == "failed" and "binary data" in by["b/garbage.obj"]["error"]
    assert all(by[k]["status"] == "ok" for k in by if k != "b/garbage.obj")
    for rel in ("a/spot.obj", "b/spot.obj"):
        assert (out / rel / "project.glb").is_file() and (out / rel / "analyze.json").is_file()
        assert by[rel]["summary"]["charts"] == 6 and by[rel]["peak_rss_mb"] > 0
    assert len(records(out)) == 5
    validate(out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == {"ok": 4, "failed": 1, "timeout": 0, "crashed": 0, "gated": 0}
    assert not (out / ".uvtool-scratch").exists()


@pytest.mark.slow
def test_crash_timeout_and_memory_fail_only_their_asset(library, tmp_path):
    bad = library / "b" / "bad.obj"
    shutil.copy(DATA / "spot.obj", bad)
    inputs = [str(library / "a"), str(bad)]
    out = tmp_path / "crash"
    recs = {Path(r["input"]).name: r for r in run(inputs, QUICK, str(out), jobs=1, job_function=crashers.crash_on_bad)}
    assert recs["bad.obj"]["status"] == "crashed" and "signal 11" in recs["bad.obj"]["error"]
    assert recs["spot.obj"]["status"] == "ok"
    out = tmp_path / "hang"  # (the crash run above compiled and cached the steps' numba kernels)
    recs = {Path(r["input"]).name: r for r in run(inputs, QUICK, str(out), jobs=1, timeout=8,
                                                   job_function=crashers.hang_on_bad)}
    assert recs["bad.obj"]["status"] == "timeout" and recs["spot.obj"]["status"] == "ok"
    out = tmp_path / "hog"
    recs = {Path(r["input"]).name: r for r in run(inputs, QUICK, str(out), jobs=1, max_memory=800 * 2**20,
                                                   job_function=crashers.hog_on_bad)}
    assert recs["bad.obj"]["status"] == "failed" and "--max-memory" in recs["bad.obj"]["error"]
    assert recs["spot.obj"]["status"] == "ok"
    validate(out)


def test_a_crash_mid_write_and_a_killed_run_leave_no_files(library, tmp_path):
    bad = library / "b" / "bad.obj"
    shutil.copy(DATA / "spot.obj", bad)
    out = tmp_path / "out"
    recs = {Path(r["input"]).name: r for r in run([str(library / "a"), str(bad)], QUICK, str(out), jobs=1,
                                                   job_function=crashers.crash_mid_write_on_bad)}
    assert recs["bad.obj"]["status"] == "crashed" and recs["spot.obj"]["status"] == "ok"
    assert list((out / "bad.obj").iterdir()) == []  # neither the whole output nor the torn one
    # A run killed mid-write leaves a temporary file and a first step's output: the next run
    # (resumed or not) starts the asset from a clean folder, and keeps the user's own files.
    (out / "spot.obj" / ".project.glb.Zq81_a.uvtool-tmp").write_bytes(b"torn")
    (out / "spot.obj" / "mine.txt").write_text("a user's note")
    (out / "spot.obj" / "analyze.json").unlink()
    recs = list(run([str(library / "a")], QUICK, str(out), jobs=1, resume=True))
    assert recs[0]["status"] == "ok" and not recs[0].get("resumed")
    assert sorted(p.name for p in (out / "spot.obj").iterdir()) == ["analyze.json", "mine.txt", "project.glb", "project.json"]


def test_gates_mark_assets(library, tmp_path):
    out = tmp_path / "out"
    recs = list(run([str(library / "a")], QUICK, str(out), fail_if=("mesh.faces > 100",)))
    assert [r["status"] for r in recs] == ["gated"] and "mesh.faces" in recs[0]["error"]
    assert (out / "spot.obj" / "analyze.json").is_file()  # the report is kept, as analyze keeps it
    with pytest.raises(UVToolError, match="no key"):
        list(run([str(library / "a")], QUICK, str(out), fail_if=("mesh.face > 1",)))


def _batch_cli(*args, **kw):
    return subprocess.Popen([sys.executable, "-c", "from uvtool.cli.main import main; main()", "batch", *map(str, args)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)


def _outputs(outdir):
    out = {}
    for p in sorted(Path(outdir).rglob("*")):
        if p.is_file() and p.name not in ("results.jsonl", "summary.json"):
            out[str(p.relative_to(outdir))] = p.read_bytes()
    return out


def _stable(recs):
    return sorted((r["input"], r["status"], r["key"], tuple(r["outputs"]), json.dumps(r["summary"])) for r in recs)


@pytest.mark.slow
def test_sigkill_then_resume_gives_the_uninterrupted_results(tmp_path):
    lib = tmp_path / "lib"
    lib.mkdir()
    for k in range(16):
        shutil.copy(DATA / "spot.obj", lib / f"spot{k}.obj")
    steps = "project cubemap; analyze --resolution 256"
    whole = tmp_path / "whole"
    p = _batch_cli(lib, "-o", whole, "--steps", steps, "--jobs", "2")
    assert p.wait(300) == 0, p.stderr.read()
    cut = tmp_path / "cut"
    p = _batch_cli(lib, "-o", cut, "--steps", steps, "--jobs", "2", start_new_session=True)
    deadline = time.time() + 300
    while time.time() < deadline:  # kill once some, not all, assets are done
        if (cut / "results.jsonl").exists() and len((cut / "results.jsonl").read_text().splitlines()) >= 2:
            break
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    done_before = len(records(cut))
    assert 0 < done_before < 16
    p = _batch_cli(lib, "-o", cut, "--steps", steps, "--jobs", "2", "--resume")
    assert p.wait(300) == 0, p.stderr.read()
    assert _stable(records(cut)) == _stable(records(whole))
    assert _outputs(cut) == _outputs(whole)
    assert len(records(cut)) == 16


def test_cli_exit_codes_and_usage_errors(library, tmp_path, run):
    r = run("batch", library / "a", "-o", tmp_path / "o", "--steps", "unwrap auto --paddin 4")
    assert r.exit_code == 2 and "--padding" in r.stderr and not (tmp_path / "o").exists()
    r = run("batch", library / "a", "-o", tmp_path / "o")
    assert r.exit_code == 2 and "--steps or --recipe" in r.stderr
    r = run("batch", library / "b" / "garbage.obj", library / "a", "-o", tmp_path / "o", "--steps", QUICK, "-j", "1")
    assert r.exit_code == 1 and json.loads(r.stdout)["status"]["failed"] == 1
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    r = run("batch", library / "a", "-o", blocker / "out", "--steps", QUICK)
    assert r.exit_code == 1 and "cannot create the output folder" in r.stderr


@pytest.mark.slow
def test_dask_gives_the_process_executor_results(library, tmp_path):
    pytest.importorskip("distributed")
    inputs = [str(library / "a"), str(library / "b")]
    a, b = tmp_path / "process", tmp_path / "dask"
    numba_threads = os.environ.get("NUMBA_NUM_THREADS")
    ra = list(run(inputs, QUICK, str(a), jobs=2))
    rb = list(run(inputs, QUICK, str(b), jobs=2, executor="dask"))
    # The workers' one-thread setting stays theirs: in this process it would clash with numba's running threads.
    assert os.environ.get("NUMBA_NUM_THREADS") == numba_threads
    strip = lambda recs: sorted((os.path.relpath(r["input"], library), r["status"], tuple(r["outputs"])) for r in recs)  # noqa: E731
    assert strip(ra) == strip(rb)
    assert _outputs(a) == _outputs(b)
    validate(b)


@pytest.mark.slow
def test_dask_isolates_crashes_and_timeouts(library, tmp_path):
    pytest.importorskip("distributed")
    bad = library / "b" / "bad.obj"
    shutil.copy(DATA / "spot.obj", bad)
    inputs = [str(library / "a"), str(bad)]
    recs = {Path(r["input"]).name: r for r in run(inputs, QUICK, str(tmp_path / "c"), jobs=1, executor="dask",
                                                   job_function=crashers.crash_on_bad)}
    assert recs["bad.obj"]["status"] == "crashed" and recs["spot.obj"]["status"] == "ok"
    recs = {Path(r["input"]).name: r for r in run(inputs, QUICK, str(tmp_path / "t"), jobs=1, executor="dask",
                                                   timeout=8, job_function=crashers.hang_on_bad)}
    assert recs["bad.obj"]["status"] == "timeout" and recs["spot.obj"]["status"] == "ok"


def test_the_library_runs_from_a_script_without_a_main_guard(tmp_path):
    """Spawned workers used to run the caller's script again (multiprocessing's spawn), and a
    script without ``if __name__ == "__main__"``, as a user writes one, died in them."""
    for name in ("a.obj", "b.obj"):
        shutil.copy(Path(__file__).parents[1] / "data" / "spot.obj", tmp_path / name)
    script = tmp_path / "user_script.py"
    script.write_text("import uvtool.batch\nprint('body ran')\n"
                      f"for r in uvtool.batch.run([{str(tmp_path)!r}], 'project planar', {str(tmp_path / 'out')!r}, "
                      "jobs=2):\n    print(r['status'])\n")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300, check=True)
    assert out.stdout.split() == ["body", "ran", "ok", "ok"]
