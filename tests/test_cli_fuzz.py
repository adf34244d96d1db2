"""Command-line fuzz: malformed invocations of every subcommand exit 2 (bad input) or 1
(I/O) with one line on stderr, no traceback, and leave no output file behind.

Each case is a valid invocation with one part broken (a bad value, a bad path, a missing
or unknown option), so that it is refused by the check of that part, before any work.
"""

from __future__ import annotations

import errno
import os
import random
from pathlib import Path

from cli import main

ROOT = Path(__file__).resolve().parents[1]

BAD_NUMBERS = ["nan", "inf", "-inf", "x", "", "1e999", "--1", "0x1g"]


def _cases(tmp) -> list[list[str]]:
    folder = tmp / "a_folder"
    folder.mkdir()
    afile = tmp / "a_file.txt"
    afile.write_text("not toml [")
    missing = str(tmp / "missing" / "x")
    bad_toml = str(afile)
    cases = []

    def vary(base: list[str], option: str, values: list[str]):
        i = base.index(option)
        for v in values:
            cases.append(base[:i + 1] + [v] + base[i + 2:])

    traction = ["traction", "--slip", "0:1:3", "--omega", "1.5", "--blade-angle-deg", "16",
                "--c3", "0.2", "--c4", "0.03", "--soil", "paper"]
    vary(traction, "--slip", ["a:b:c", "0:1:0", "0:1:1", "2:3:4", "nan:1:3", "0:1",
                              "0:1:1e9", ""])
    vary(traction, "--omega", ["nan", "0", "inf", "x"])
    vary(traction, "--blade-angle-deg", ["0", "90", "-5", "nan", "x"])
    vary(traction, "--c3", ["2", "-1", "nan"])
    vary(traction, "--c4", ["-1", "nan", "5"])
    vary(traction, "--soil", ["mud", ""])
    cases.append(traction + ["--variant", "exact"])
    cases.append(traction + ["--scenario", "nope"])
    cases.append(traction + ["--scenario", bad_toml])

    drawbar = ["drawbar", "--slip", "0:0.4:3", "--omega", "3", "--plot", str(tmp / "d.png")]
    vary(drawbar, "--slip", ["a:b:c", "0:1:1", "0:2:3", "-0.1:1:3", "nan:1:3", "0:1", ""])
    vary(drawbar, "--omega", ["nan", "0", "-3", "101", "x"])
    vary(drawbar, "--plot", [str(tmp / "d.txt"), str(folder), missing + ".png"])
    cases.append(drawbar + ["--scenario", "nope"])
    sinkage = ["sinkage", "--load", "10:60:3", "--plot", str(tmp / "s.png")]
    vary(sinkage, "--load", ["0:60:3", "10:1e9:3", "x", "10:60:1", "nan:60:3", "10:60"])
    vary(sinkage, "--plot", [str(tmp / "s.txt"), missing + ".png"])
    cases.append(sinkage + ["--scenario", bad_toml])
    slope = ["slope", "--mode", "climb", "--tolerance", "1", "--plot", str(tmp / "p.png")]
    vary(slope, "--mode", ["up", ""])
    vary(slope, "--tolerance", ["0", "11", "nan", "x"])
    vary(slope, "--plot", [str(tmp / "p.txt"), missing + ".png"])
    cases.append(slope + ["--duration", "0"])
    cases.append(slope + ["--scenario", "nope"])

    simulate = ["simulate", "--speeds", "3,-3", "--duration", "1"]
    vary(simulate, "--speeds", ["3", "a,b", "nan,1", "100,100", "3,-3,1", "", ","])
    vary(simulate, "--duration", ["0", "-1", *BAD_NUMBERS, "3601"])
    cases.append(simulate + ["--html", str(folder)])
    cases.append(simulate + ["--html", missing + ".html"])
    cases.append(simulate + ["--html", str(tmp / "x.txt")])
    cases.append(simulate + ["--scenario", "nope"])
    cases.append(["simulate", "--mode", "fly"])
    cases.append(["simulate", "--mode", "co-rotate", "--speeds", "1,1"])
    cases.append(["simulate"])

    plan = ["plan", "--goal", "0.1,0,0", "--out", str(tmp / "p.json")]
    vary(plan, "--goal", ["1,2", "a,b,c", "nan,0,0", "0,0,1000", "1,2,3,4", "", "inf,0,0"])
    vary(plan, "--out", [str(tmp / "p.txt"), str(folder), missing + ".json"])
    for option, values in (("--duration", ["0", "-3", "nan", "x", "1e9"]),
                           ("--nodes", ["0", "2", "100000", "x"]),
                           ("--transcription", ["euler"]), ("--scenario", ["nope", bad_toml])):
        cases += [plan + [option, v] for v in values]
    cases.append(["plan", "--goal", "0.1,0,0"])

    run = ["run", "--goal", "0.1,0,0", "--html", str(tmp / "r.html")]
    vary(run, "--goal", ["1,2", "x,0,0", "0,0,721"])
    vary(run, "--html", [str(folder), missing + ".html", str(tmp / "r.htm")])
    for option, values in (("--duration", ["0", "3601", "nan"]), ("--world", ["nope"]),
                           ("--scenario", ["nope"]),
                           ("--obstacle", ["1,2", "5,5,0", "x,y,z", "5,5,nan", "5,5,101"]),
                           ("--polygon", ["5,5,6", "5,5,6,5,7,5", "5,5,6,5,5.5,5.1,6,6,5,6",
                                          "x,1,2,3,4,5", ",".join(["5"] * 18)])):
        cases += [run + [option, v] for v in values]

    demo = ["demo", "--out", str(tmp / "demo_out")]
    cases += [demo + ["--only", v] for v in ("fly", "straight,fly", ",x")]
    cases += [["demo", "--out", str(afile)], ["demo", "--out", missing],
              demo + ["--scenario", "nope"]]
    cases += [["figures", "--out", str(afile)], ["figures", "--out", missing], ["figures"]]
    cases += [["scenario", "show", "nope"], ["scenario", "show", bad_toml],
              ["scenario", "show", missing + ".toml"], ["scenario"], ["scenario", "list"]]

    data = "data/soil-tests/rs-dense"
    soil = ["calibrate", "soil", "--plate", f"{data}/plate_b68-lpt-023.csv", "--shear",
            f"{data}/shear_b68-ds-fc-1c-n294.csv", "--out", str(tmp / "s.toml")]
    cases += [soil[:3] + [missing + ".csv"] + soil[4:],
              soil[:5] + [missing + ".csv"] + soil[6:],
              soil[:7] + [str(tmp / "s.txt")], soil[:7] + [str(folder)],
              soil + ["--tests", missing + ".csv"], soil + ["--density", "-1"],
              soil + ["--cohesion", "nan"], soil]  # the last: one plate size, one stress
    traction_cal = ["calibrate", "traction", "--bench", missing + ".csv", "--out",
                    str(tmp / "t.toml")]
    cases += [traction_cal, traction_cal + ["--parameters", "c9"], ["calibrate"]]
    cases += [["study", missing + ".toml", "--out", str(tmp / "st")],
              ["study", bad_toml, "--out", str(tmp / "st")],
              ["study", "studies/screw_design.toml", "--out", str(tmp / "st"), "--workers",
               "0"],
              ["study", "studies/screw_design.toml", "--out", str(afile)],
              ["study", "studies/screw_design.toml", "--out", str(tmp / "st"),
               "--scheduler", "tcp://x:1", "--workers", "2"]]
    cases += [[], ["fly"], ["--nope"], ["simulate", "--speeds", "3,-3", "--bogus"]]
    # an unknown option appended to a few valid invocations of each command
    rng = random.Random(7)
    for base in (traction, simulate, plan, run, demo):
        cases.append(base + [rng.choice(["--x", "-z", "--duration-s", "--json=1"])])
    return cases


def test_malformed_invocations_exit_2_or_1_with_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)  # the data and study paths are relative to the repository
    cases = _cases(tmp_path)
    assert len(cases) >= 100
    before = set(tmp_path.rglob("*"))
    failures = []
    for argv in cases:
        try:
            code = main(argv)
        except SystemExit as stop:  # argparse
            code = stop.code
        err = capsys.readouterr().err
        lines = [line for line in err.splitlines() if line.strip()]
        if code not in (1, 2) or len(lines) != 1 or "Traceback" in err:
            failures.append((argv, code, err[-300:]))
    assert not failures, "\n".join(map(str, failures[:10])) + f"\n{len(failures)} failed"
    after = set(tmp_path.rglob("*"))
    assert after == before, sorted(map(str, after - before))


def test_a_failed_write_is_one_line_exit_1_and_damages_nothing(tmp_path, capsys,
                                                                monkeypatch):
    """A full disk after the work: one line naming the file, exit 1, the old file intact,
    no temporary file left."""
    import rover.files

    out = tmp_path / "plot.html"
    out.write_text("the previous recording")

    def full(src, dst):
        raise OSError(errno.ENOSPC, "No space left on device", str(dst))

    monkeypatch.setattr(rover.files.os, "replace", full)
    code = main(["simulate", "--speeds", "3,-3", "--duration", "0.5", "--html", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 1 and len(err.splitlines()) == 1, err
    assert str(out) in err and "No space left" in err
    assert out.read_text() == "the previous recording"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plot.html"]


def test_a_device_or_pipe_is_not_an_output_file(tmp_path, capsys):
    assert main(["simulate", "--speeds", "3,-3", "--duration", "600", "--html",
                 "/dev/full"]) == 2  # refused at once, not after a 600 s simulation
    assert "--html" in capsys.readouterr().err
    fifo = tmp_path / "x.html"
    os.mkfifo(fifo)
    assert main(["simulate", "--speeds", "3,-3", "--html", str(fifo)]) == 2
    assert "not a regular file" in capsys.readouterr().err
