"""``--launcher slurm`` scripts and the sweep command line (no simulation runs)."""

import os
import subprocess
import sys

import pytest
from test_sweep_pool import SCENES, fake_run_scene

from liggghts_drum.errors import InputError
from liggghts_drum.sweep import parse_sweep
from liggghts_drum.sweep.slurm import write_slurm
from liggghts_drum.sweep.workspace import Workspace

ROOT = SCENES.parents[2]


def cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "liggghts_drum", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd or ROOT,
        timeout=300,
    )


def write_sweep(tmp_path, body='[sweep.product]\n"contact.mu_p" = [0.3, 0.7]\n'):
    f = tmp_path / "s.toml"
    f.write_text(f'[sweep]\nname = "s"\nbase = "{SCENES / "small.toml"}"\nworkspace = "{tmp_path / "ws"}"\n' + body)
    return f


def test_slurm_scripts_pass_bash_n_and_name_the_right_commands(tmp_path):
    f = write_sweep(tmp_path)
    r = cli(
        "sweep", f, "--launcher", "slurm", "--np", "2", "--jobs", "8", "--slurm-partition", "short", "--sbatch=--mem=2G"
    )
    assert r.returncode == 0, r.stderr
    folder = tmp_path / "ws" / "slurm"
    array, collect, submit = (folder / n for n in ("array.sbatch", "collect.sbatch", "submit.sh"))
    for script in (array, collect, submit):
        assert subprocess.run(["bash", "-n", str(script)], capture_output=True).returncode == 0, script
    text = array.read_text()
    assert "#SBATCH --array=0-1%8" in text and "#SBATCH --ntasks=2" in text
    assert "#SBATCH --partition=short" in text and "#SBATCH --mem=2G" in text
    assert '-m liggghts_drum sweep --point "$WS/$POINT"' in text and sys.executable in text
    assert "-m liggghts_drum sweep --collect" in collect.read_text()
    assert "sbatch --parsable array.sbatch" in submit.read_text() and "afterany" in submit.read_text()
    points = (folder / "points.txt").read_text().split()
    assert len(points) == 2 and all((tmp_path / "ws" / p / "scene.toml").exists() for p in points)
    # --np 2 is in the scenes the tasks will run
    assert all("np = 2" in (tmp_path / "ws" / p / "scene.toml").read_text() for p in points)


def prepared(tmp_path, done=True):
    sw = parse_sweep(
        {
            "sweep": {
                "name": "s",
                "base": "scenes/small.toml",
                "workspace": str(tmp_path / "ws"),
                "product": {"contact.mu_p": [0.3, 0.7]},
            }
        },
        folder=SCENES.parent,
    )
    ws = Workspace(sw.workspace)
    ws.prepare(sw)
    if done:
        for p in sw.points:
            fake_run_scene(p.scene, ws.point_dir(p.digest))
    return sw, ws


def test_slurm_array_task_runs_its_point(tmp_path):
    """A task of the array (here: bash, task id 1) runs the point command on the right folder."""
    sw, ws = prepared(tmp_path)  # done already, so the task returns at once without simulating
    paths = write_slurm(ws, [p.digest for p in sw.points], name="s")
    env = dict(os.environ, SLURM_ARRAY_TASK_ID="1")
    r = subprocess.run(["bash", str(paths["array"])], env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr + (ws.point_dir(sw.points[1].digest) / "sweep.log").read_text()
    r = subprocess.run(["bash", str(paths["collect"])], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert (ws.root / "summary.csv").read_text().count("\n") == 3


def test_bad_sweep_file_exits_2_with_one_line(tmp_path):
    f = write_sweep(tmp_path, '[sweep.product]\n"particles.mu_p" = [0.3]\n')
    r = cli("sweep", f)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1
    assert lines[0].startswith("error: sweep.product.particles.mu_p: ")
    assert "Traceback" not in r.stderr


def test_too_many_jobs_exit_2(tmp_path):
    r = cli("sweep", write_sweep(tmp_path), "--jobs", str((os.cpu_count() or 1) + 1), "--dry-run")
    assert r.returncode == 0  # a dry run launches nothing
    r = cli("sweep", write_sweep(tmp_path), "--jobs", "64", "--np", "64", "-q")
    assert r.returncode == 2 and r.stderr.startswith("error: --np") and "Traceback" not in r.stderr


def test_dry_run_lists_points(tmp_path):
    r = cli("sweep", write_sweep(tmp_path), "--dry-run", "-o", tmp_path / "other")
    assert r.returncode == 0 and r.stdout.count("pending") == 2 and "small_mu_p0.3" in r.stdout
    assert str(tmp_path / "other") in r.stdout  # -o (as README writes it) is the workspace
    assert not (tmp_path / "ws").exists() and not (tmp_path / "other").exists()


# ---- --mpi, --slurm-setup, --requeue, --timeout-s against --slurm-time (issue 14, item 5) ---------------


SETUP = """\
# a site's module lines, as written
export LD_TEST_SETUP="it's; $(echo run) \\"quoted\\""
echo "$LD_TEST_SETUP ${UNSET_BY_MODULES}" > "$SETUP_MARKER"; echo second >> "$SETUP_MARKER"
"""


def test_mpi_setup_and_requeue_go_into_the_scripts_and_the_setup_runs_as_written(tmp_path):
    sw, ws = prepared(tmp_path)
    setup = tmp_path / "setup.sh"
    setup.write_text(SETUP.replace("\n", "\r\n"))  # CRLF line ends are taken as LF
    paths = write_slurm(
        ws, [p.digest for p in sw.points], name="s", mpi="srun", setup=setup, requeue=True, time_limit="02:00:00"
    )
    for key in ("array", "collect", "submit"):
        r = subprocess.run(["bash", "-n", str(paths[key])], capture_output=True, text=True)
        assert r.returncode == 0 and not r.stderr, (key, r.stderr)
    array = paths["array"].read_text().splitlines()
    assert "#SBATCH --requeue" in array and "#SBATCH --signal=B:USR1@300" in array
    assert "export LIGGGHTS_DRUM_MPI=srun" in array
    body = SETUP.splitlines()
    for text in (array, paths["collect"].read_text().splitlines()):
        i = text.index("set +u")
        assert text[i + 1 : i + 1 + len(body)] == body and text[i + 1 + len(body)] == "set -u"
    assert array.index("set -u") < next(i for i, ln in enumerate(array) if "sweep --point" in ln)
    assert not any(ln.startswith("exec ") for ln in array)  # in the background, under the USR1 trap
    # the task runs its setup (;, $(), quotes as the shell reads them) before the point, with set -u off
    marker = tmp_path / "marker"
    env = dict(os.environ, SLURM_ARRAY_TASK_ID="0", SETUP_MARKER=str(marker))
    r = subprocess.run(["bash", str(paths["array"])], env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert marker.read_text() == 'it\'s; run "quoted" \nsecond\n'


@pytest.mark.parametrize(
    "text,why",
    [
        ('echo "unclosed\n', "bash -n"),
        ("x=$(echo\n", "bash -n"),
        ("cat <<EOF\nnever closed\n", "bash -n"),  # would swallow the script's own lines
        ("module load a\x1b[2J\n", "printable"),
        ("module load a\rrm -rf ~\n", "printable"),
        ("#SBATCH --mem=1T\n", "--sbatch"),
        (b"\xff\xfe module\n", "UTF-8"),
    ],
)
def test_hostile_setup_files_are_refused_in_one_line_before_any_script(tmp_path, capsys, text, why):
    from liggghts_drum.cli import main

    setup = tmp_path / "setup.sh"
    setup.write_bytes(text if isinstance(text, bytes) else text.encode())
    status = main(["sweep", str(write_sweep(tmp_path)), "--launcher", "slurm", "--slurm-setup", str(setup)])
    err = capsys.readouterr().err
    assert status == 2 and err.startswith("error: --slurm-setup: ") and len(err.strip().splitlines()) == 1, err
    assert why in err and "Traceback" not in err
    assert not (tmp_path / "ws" / "slurm").exists()


def test_a_setup_path_with_a_line_break_and_a_missing_file_are_refused(tmp_path):
    sw, ws = prepared(tmp_path, done=False)
    for bad in (tmp_path / "set\nup.sh", tmp_path / "missing.sh"):
        with pytest.raises(InputError, match="^--slurm-setup: "):
            write_slurm(ws, [p.digest for p in sw.points], name="s", setup=bad)
    with pytest.raises(InputError, match="^--mpi: "):
        write_slurm(ws, [p.digest for p in sw.points], name="s", mpi="srun; rm -rf ~")
    assert not (ws.root / "slurm").exists()


@pytest.mark.parametrize(
    "time_limit,timeout_s,requeue,ok",
    [
        ("01:00:00", 3000.0, False, True),  # 3000 + 600 s for the analysis = 3600
        ("01:00:00", 3001.0, False, False),
        ("60", 3600.0, False, False),  # minutes: the whole hour, nothing left for the analysis
        ("2-00:00:00", 0.9 * 172800, False, True),  # 10 % kept
        ("2-00:00:00", 0.9 * 172800 + 1, False, False),
        ("UNLIMITED", 1e9, False, True),
        ("10", None, True, False),  # 600 s: SIGUSR1 at 300 s before the end leaves too little
        ("11", None, True, True),
    ],
)
def test_timeout_must_fit_the_time_limit_with_a_margin_for_the_analysis(tmp_path, time_limit, timeout_s, requeue, ok):
    sw, ws = prepared(tmp_path, done=False)
    call = dict(name="s", time_limit=time_limit, timeout_s=timeout_s, requeue=requeue)
    if ok:
        assert write_slurm(ws, [p.digest for p in sw.points], **call)["array"].exists()
    else:
        with pytest.raises(InputError) as e:
            write_slurm(ws, [p.digest for p in sw.points], **call)
        assert e.value.key == ("--slurm-time" if requeue else "--timeout-s")
        assert not (ws.root / "slurm").exists()


def test_command_line_refuses_a_timeout_longer_than_the_time_limit(tmp_path):
    r = cli("sweep", write_sweep(tmp_path), "--launcher", "slurm", "--slurm-time", "1:00:00", "--timeout-s", "3600")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: --timeout-s: 3600.0 — at most 3000 s")
    r = cli("sweep", write_sweep(tmp_path), "--launcher", "slurm", "--mpi", "srun", "--requeue")
    assert r.returncode == 0, r.stderr
    assert "export LIGGGHTS_DRUM_MPI=srun" in (tmp_path / "ws" / "slurm" / "array.sbatch").read_text()


def test_requeue_lead_sets_the_signal_line(tmp_path):
    sw, ws = prepared(tmp_path, done=False)
    digests = [p.digest for p in sw.points]
    paths = write_slurm(ws, digests, name="s", requeue=True, time_limit="02:00:00", requeue_lead_s=900)
    array = paths["array"].read_text().splitlines()
    assert [ln for ln in array if ln.startswith("#SBATCH --signal")] == ["#SBATCH --signal=B:USR1@900"]
    assert "#SBATCH --requeue" in array
    # the default is 300 s; 31 s is the least (LIGGGHTS' 30 s restart grace), 7199 s the most here
    for lead, want in ((None, 300), (31, 31), (7199, 7199)):
        kw = {} if lead is None else {"requeue_lead_s": lead}
        # a lead past half the time limit leaves the point too little: --slurm-time's own rule
        limit = "02:00:00" if lead != 7199 else "5:00:00"
        text = write_slurm(ws, digests, name="s", requeue=True, time_limit=limit, **kw)["array"].read_text()
        assert f"#SBATCH --signal=B:USR1@{want}\n" in text


@pytest.mark.parametrize(
    "lead, requeue, time_limit, why",
    [
        (30, True, "02:00:00", "more than the 30 s LIGGGHTS gets to write its restart"),
        (0, True, "02:00:00", "more than the 30 s"),
        (-5, True, "02:00:00", "more than the 30 s"),
        (120.5, True, "02:00:00", "whole seconds"),
        ("soon", True, "02:00:00", "whole seconds"),
        (7200, True, "02:00:00", "less than --slurm-time 02:00:00 (7200 s)"),
        (9000, True, "02:00:00", "less than --slurm-time"),
        (70000, True, "UNLIMITED", "at most 65535 s"),
        (600, False, "02:00:00", "only with --requeue"),
    ],
)
def test_requeue_lead_is_refused_outside_the_restart_grace_and_the_time_limit(tmp_path, lead, requeue, time_limit, why):
    sw, ws = prepared(tmp_path, done=False)
    with pytest.raises(InputError) as e:
        write_slurm(
            ws, [p.digest for p in sw.points], name="s", requeue=requeue, time_limit=time_limit, requeue_lead_s=lead
        )
    assert e.value.key == "--requeue-lead-s" and why in e.value.one_line()
    assert e.value.one_line().startswith(f"error: --requeue-lead-s: {lead!r} — ")
    assert not (ws.root / "slurm").exists()


def test_command_line_takes_the_requeue_lead_and_refuses_a_bad_one_in_one_line(tmp_path):
    sweep = write_sweep(tmp_path)
    base = ("sweep", sweep, "--launcher", "slurm", "--requeue", "--slurm-time", "1:00:00")
    r = cli(*base, "--requeue-lead-s", "20")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert lines[0].startswith("error: --requeue-lead-s: 20 — whole seconds, more than the 30 s")
    r = cli(*base, "--requeue-lead-s", "3600")
    assert r.returncode == 2 and r.stderr.strip().startswith("error: --requeue-lead-s: 3600 — less than --slurm-time")
    r = cli(*base, "--requeue-lead-s", "abc")
    assert r.returncode == 2 and r.stderr.strip().startswith("error: --requeue-lead-s: 'abc' — whole seconds")
    assert not (tmp_path / "ws" / "slurm").exists()
    r = cli(*base, "--requeue-lead-s", "120")
    assert r.returncode == 0, r.stderr
    assert "#SBATCH --signal=B:USR1@120\n" in (tmp_path / "ws" / "slurm" / "array.sbatch").read_text()


def fake_srun(tmp_path, monkeypatch):
    """Do-nothing ``srun`` and ``liggghts`` first on PATH (the launcher needs only to find them)."""
    fake = tmp_path / "bin"
    fake.mkdir()
    for name in ("srun", "liggghts"):
        (fake / name).write_text("#!/bin/sh\n")
        (fake / name).chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake}:{os.environ['PATH']}")
    monkeypatch.setenv("LIGGGHTS_BIN", str(fake / "liggghts"))
    return fake


def test_srun_starts_a_multi_rank_point_as_a_job_step(tmp_path, monkeypatch):
    from liggghts_drum.liggghts.launcher import MPI_ENV, Launcher

    fake = fake_srun(tmp_path, monkeypatch)
    cmd = Launcher(np=4, mpirun="srun").command("in.liggghts", "log.liggghts")
    assert cmd[:3] == [str(fake / "srun"), "--ntasks", "4"] and "-np" not in cmd
    monkeypatch.setenv(MPI_ENV, "srun")  # what the array script exports for --mpi srun
    assert Launcher(np=2).command("in.liggghts", "log.liggghts")[:3] == [str(fake / "srun"), "--ntasks", "2"]
    assert Launcher(np=1).command("in.liggghts", "log.liggghts")[0] != str(fake / "srun")  # one rank: no launcher


def test_srun_gets_the_pmix_plugin_unless_told_otherwise(tmp_path, monkeypatch):
    from liggghts_drum.liggghts.launcher import SRUN_MPI_ENV, Launcher

    fake = fake_srun(tmp_path, monkeypatch)
    monkeypatch.delenv(SRUN_MPI_ENV, raising=False)
    cmd = Launcher(np=4, mpirun="srun").command("in.liggghts", "log.liggghts")
    assert cmd[:4] == [str(fake / "srun"), "--ntasks", "4", "--mpi=pmix"]
    monkeypatch.setenv(SRUN_MPI_ENV, "pmi2")
    assert "--mpi=pmi2" in Launcher(np=2, mpirun="srun").command("in.liggghts", "log.liggghts")
    monkeypatch.setenv(SRUN_MPI_ENV, "")
    assert not any(a.startswith("--mpi") for a in Launcher(np=2, mpirun="srun").command("in.liggghts", "x"))
