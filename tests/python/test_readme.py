"""Every code block of the README's quick starts runs (issue 17), as a user
would run it from the repository's root, and prints what the README shows.

A block is marked by the comment before it: `readme-test: run` runs it
(`sh` with bash, `python` with the venv's python) and the `text` block after
it must appear in what it printed, line by line in order (`...` skips
lines; with `numbers vary`, the numbers of a line may differ);
`readme-test: syntax only (why)` is only parsed (`bash -n`): it needs
hardware (the same host runs on vcan in the UML tests). Every block of a
quick start is marked, or this test fails.

The blocks run in a scratch directory inside target/ whose entries link to
the repository's (so `target/release/wheelbot`, `examples/`, `.venv` are
where the README says, and what the blocks write stays out of the tree).
The bridge's fixed port 7447 is replaced by a free one, so that a bridge a
developer runs cannot answer instead."""

import os
import re
import shutil
import socket
import subprocess

import pytest

from conftest import ROOT

NUMBER = re.compile(r"-?\d+(\.\d+)?(e-?\d+)?")


def blocks():
    """(section, marker, language, code, shown output) of each quick-start
    block, in order."""
    text = (ROOT / "README.md").read_text()
    out = []
    for sec in re.split(r"\n(?=## )", text):
        title = sec.splitlines()[0]
        if not title.startswith("## Quick start"):
            continue
        parts = re.split(r"(<!-- readme-test: [^>]*-->\n)?```(\w+)\n(.*?)```", sec, flags=re.S)
        # re.split yields [text, marker, lang, code, text, ...]
        items = [(parts[i], parts[i + 1], parts[i + 2]) for i in range(1, len(parts) - 1, 4)]
        for k, (marker, lang, code) in enumerate(items):
            if lang == "text":
                continue
            shown = items[k + 1][2] if k + 1 < len(items) and items[k + 1][1] == "text" else None
            out.append((title, (marker or "").strip(), lang, code, shown))
    return out


def test_every_quick_start_block_is_marked():
    bs = blocks()
    faces = {t for t, *_ in bs}
    for face in ["the command line", "the FMU in fmpy", "the Zenoh bridge", "hardware in the loop",
                 "the jump designer"]:
        assert f"## Quick start: {face}" in faces, face
    for title, marker, lang, code, shown in bs:
        assert marker.startswith("<!-- readme-test: run") or marker.startswith("<!-- readme-test: syntax only ("), \
            f"{title}: a {lang} block without a readme-test mark:\n{code}"
        if "run" in marker.split(":")[1].split(",")[0]:
            assert shown is not None, f"{title}: a run block shows what it prints"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def scratch():
    d = ROOT / "target" / "readme-test"
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir(parents=True)
    for name in ["target", "examples", ".venv", "scripts", "docs"]:
        os.symlink(ROOT / name, d / name)
    yield d
    shutil.rmtree(d, ignore_errors=True)


def matches(shown, printed, numbers_vary):
    """Every shown line appears in what was printed, in order; `...` skips."""
    got = [line.rstrip() for line in printed.splitlines()]
    norm = (lambda s: NUMBER.sub("#", s)) if numbers_vary else (lambda s: s)
    i = 0
    for want in shown.splitlines():
        want = want.rstrip()
        if want.strip() in ("...", ""):
            continue
        while i < len(got) and norm(got[i]) != norm(want):
            i += 1
        if i == len(got):
            return f"`{want}` not printed (in order):\n{printed}"
        i += 1
    return None


@pytest.mark.parametrize("index", range(len(blocks())))
def test_the_readme_block_runs_and_prints_what_it_shows(index, scratch):
    title, marker, lang, code, shown = blocks()[index]
    if "syntax only" in marker:
        assert lang == "sh"
        r = subprocess.run(["bash", "-n"], input=code, text=True, capture_output=True)
        assert r.returncode == 0, f"{title}: {r.stderr}"
        return
    code = code.replace("127.0.0.1:7447", f"127.0.0.1:{free_port()}")
    if lang == "sh":
        cmd = ["bash", "-euo", "pipefail", "-c", code]
    elif lang == "python":
        cmd = [str(ROOT / ".venv" / "bin" / "python"), "-c", code]
    else:
        pytest.fail(f"{title}: a {lang} block cannot be run")
    r = subprocess.run(cmd, cwd=scratch, capture_output=True, text=True, timeout=600)
    printed = r.stdout + r.stderr
    assert r.returncode == 0, f"{title}:\n{code}\nexit {r.returncode}:\n{printed}"
    miss = matches(shown, printed, "numbers vary" in marker)
    assert miss is None, f"{title}: {miss}"
