"""``quatlab cases`` and ``quatlab grade`` against a live server, in a subprocess (stdlib client)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from quatlab.api.suites import SUITES


def quatlab(*args, url):
    return subprocess.run([sys.executable, "-m", "quatlab.cli", *args, "--url", url],
                          capture_output=True, text=True, timeout=60)


def test_cases_prints_the_apis_cases(live_server):
    out = quatlab("cases", "slerp", "--seed", "42", "-n", "3", url=live_server.url)
    assert out.returncode == 0, out.stderr
    reply = json.loads(out.stdout)
    assert reply["suite"] == "slerp" and reply["seed"] == 42 and len(reply["cases"]) == 3
    import httpx
    same = httpx.get(f"{live_server.url}/api/v1/grade/slerp/cases", params={"seed": 42, "n": 3}).json()
    assert reply == same


def test_grade_exit_codes_and_formats(live_server, tmp_path):
    cases = json.loads(quatlab("cases", "cn", "--seed", "1", "-n", "4", url=live_server.url).stdout)["cases"]

    def answer(q):
        return [-c for c in q] if q[0] < 0 else q

    right = [{"id": c["id"], "output": answer(c["input"]["q"])} for c in cases]
    path = tmp_path / "answers.json"
    path.write_text(json.dumps(right))
    out = quatlab("grade", "cn", str(path), "--seed", "1", url=live_server.url)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("score: 4 / 4 (cn, seed 1") and "FAIL" not in out.stdout and out.stderr == ""
    out = quatlab("grade", "cn", str(path), "--seed", "1", "--json", url=live_server.url)
    assert json.loads(out.stdout)["score"] == 4 and out.stderr == ""

    # a full request file, one answer negated: exact fails it (exit 1), rotation passes it
    wrong = [dict(a) for a in right]
    wrong[2]["output"] = [-c for c in wrong[2]["output"]]
    path.write_text(json.dumps({"seed": 1, "n": 4, "answers": wrong}))
    out = quatlab("grade", "cn", str(path), url=live_server.url)
    assert out.returncode == 1
    # the summary: a line per failing case with its message, then the score; no floats to 16 digits
    lines = out.stdout.splitlines()
    assert len(lines) == 2 and lines[0].startswith("FAIL cn-2: right rotation, wrong sign")
    assert lines[1].startswith("score: 3 / 4")
    reply = json.loads(quatlab("grade", "cn", str(path), "--json", url=live_server.url).stdout)
    assert reply["score"] == 3 and "wrong sign" in reply["cases"][2]["message"]
    assert quatlab("grade", "cn", str(path), "--compare", "rotation", url=live_server.url).returncode == 0

    out = quatlab("grade", "cn", str(path), "--format", "gradescope", url=live_server.url)
    assert out.returncode == 1 and len(json.loads(out.stdout)["tests"]) == 4
    out = quatlab("grade", "cn", str(path), "--format", "prairielearn", url=live_server.url)
    assert json.loads(out.stdout)["score"] == pytest.approx(0.75)


def test_errors_are_reported_not_raised(live_server, tmp_path):
    out = quatlab("cases", "nope", url=live_server.url)
    assert out.returncode == 2 and "404" in out.stderr and "Traceback" not in out.stderr
    path = tmp_path / "bad.json"
    path.write_text("{not json")
    out = quatlab("grade", "cn", str(path), url=live_server.url)
    assert out.returncode == 2 and "cannot read" in out.stderr
    out = quatlab("cases", "cn", url="http://127.0.0.1:9")  # nothing listens on port 9
    assert out.returncode == 2 and "cannot reach" in out.stderr


def test_a_closed_pipe_ends_quietly(live_server):
    # `quatlab cases slerp -n 1000 | head -1`: the reader stops early; no BrokenPipeError traceback
    proc = subprocess.Popen([sys.executable, "-m", "quatlab.cli", "cases", "slerp", "-n", "1000", "--url",
                             live_server.url], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout.readline().strip() == b"{"
    proc.stdout.close()  # what head does after its lines
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141 and err == "", err


@pytest.mark.parametrize("suite", sorted(SUITES))
@pytest.mark.parametrize("compare", ["exact", "rotation"])
def test_every_number_the_cli_prints_is_the_quantity_it_names(live_server, tmp_path, capsys, suite, compare):
    """`quatlab grade`'s summary, for every suite in both modes (in this process: the CLI's own code,
    over HTTP to the live server; a subprocess per suite would only add Python's start)."""
    import httpx

    from quatlab.cli import main
    from tests.messages import assert_numbers_named, wrong_answers
    api = f"{live_server.url}/api/v1"
    cases = httpx.get(f"{api}/grade/{suite}/cases", params={"seed": 3, "n": 8}).json()["cases"]
    endpoint = {s["name"]: s["endpoint"] for s in httpx.get(f"{api}/grade/suites").json()["suites"]}[suite]
    expected = {c["id"]: httpx.post(api + endpoint, json=c["input"]).json()["result"] for c in cases}
    answers = []
    for k, c in enumerate(cases):  # each case gets one kind of mistake, in turn
        wrong = wrong_answers(suite, expected[c["id"]])
        answers.append({"id": c["id"], "output": wrong[k % len(wrong)]})
    path = tmp_path / "answers.json"
    path.write_text(json.dumps({"seed": 3, "n": 8, "answers": answers}))
    assert main(["grade", suite, str(path), "--compare", compare, "--url", live_server.url]) == 1
    fails = [line for line in capsys.readouterr().out.splitlines() if line.startswith("FAIL ")]
    assert len(fails) == 8
    got = {a["id"]: a["output"] for a in answers}
    for line in fails:
        cid, message = line[len("FAIL "):].split(": ", 1)
        assert_numbers_named(suite, message, expected[cid], got[cid], 1e-6, 1e-6)
