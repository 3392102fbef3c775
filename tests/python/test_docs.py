"""The manual and the README: the book builds with the pinned mdbook, every
internal link and anchor of it resolves offline, no link leaves it but for
stable public documentation, the command line's chapter names every option
the binary takes, the README is a short front door whose two commands are
the ones CI and the main job run, and nothing in the repository points at
files outside it (`../shared`)."""

import html.parser
import pathlib
import re
import subprocess
import urllib.parse

import pytest

from conftest import ROOT

# Where a link may leave the book: stable public documentation only.
ALLOWED_HOSTS = {
    "fmi-standard.org",
    "docs.rs",
    "doc.rust-lang.org",
    "rust-lang.github.io",
    "docs.python.org",
    "www.kernel.org",
    "docs.kernel.org",
    "zenoh.io",
    "tinymovr.readthedocs.io",
    "fmpy.readthedocs.io",
    "openmodelica.org",
}


class Links(html.parser.HTMLParser):
    """Every id (and name) an HTML page defines, and every href and src it
    uses."""

    def __init__(self):
        super().__init__()
        self.ids, self.refs = set(), []

    def handle_starttag(self, tag, attrs):
        for k, v in attrs:
            if v is None:
                continue
            if k in ("id", "name"):
                self.ids.add(v)
            elif k in ("href", "src"):
                self.refs.append((tag, k, v))


def parse(path):
    p = Links()
    p.feed(path.read_text(errors="replace"))
    return p


@pytest.fixture(scope="module")
def book(tmp_path_factory):
    out = tmp_path_factory.mktemp("book")
    r = subprocess.run([str(ROOT / "scripts" / "mdbook.sh"), "build", str(ROOT / "docs"), "-d", str(out)],
                       capture_output=True, text=True, timeout=1200)
    assert r.returncode == 0, r.stdout + r.stderr
    # mdbook warns of what it could not resolve itself; none may remain.
    assert "WARN" not in r.stderr and "ERROR" not in r.stderr, r.stderr
    return out


def test_every_chapter_of_the_conventions_is_in_the_book(book):
    summary = (ROOT / "docs" / "src" / "SUMMARY.md").read_text()
    for name in ["introduction", "model", "contact", "cli", "fmu", "variables", "bridge", "security", "hil",
                 "hil-hardware", "designer", "python", "distributed", "fit", "benchmarks", "robustness",
                 "contributing"]:
        assert f"({name}.md)" in summary, name
        assert (book / f"{name}.html").is_file(), name


def test_every_link_and_anchor_of_the_book_resolves_offline(book):
    pages = {p: parse(p) for p in book.rglob("*.html")}
    assert len(pages) > 15
    bad = []
    for page, links in pages.items():
        for tag, attr, ref in links.refs:
            if tag == "base":  # the 404 page's site root, for a served book
                continue
            u = urllib.parse.urlsplit(ref)
            where = f"{page.relative_to(book)}: {tag} {attr}={ref!r}"
            if u.scheme in ("http", "https"):
                if u.hostname not in ALLOWED_HOSTS:
                    bad.append(f"{where}: leaves the book for {u.hostname}, not stable public documentation")
                continue
            if u.scheme or ref.startswith("//"):
                if u.scheme != "javascript":
                    bad.append(f"{where}: a {u.scheme or 'protocol-relative'} link")
                continue
            target = page if u.path == "" else (page.parent / urllib.parse.unquote(u.path)).resolve()
            if u.path.endswith("/"):
                target = target / "index.html"
            if not str(target).startswith(str(book.resolve())) and target != page:
                bad.append(f"{where}: leaves the book's directory")
                continue
            if not target.exists():
                bad.append(f"{where}: no such file")
                continue
            if u.fragment and target.suffix == ".html":
                ids = pages[target].ids if target in pages else parse(target).ids
                if urllib.parse.unquote(u.fragment) not in ids:
                    bad.append(f"{where}: no anchor #{u.fragment} in {target.name}")
    assert not bad, "\n".join(bad)


def test_the_variable_table_is_in_the_book(book):
    page = (book / "variables.html").read_text()
    for name in ["m_o", "rtol", "contact_model", "psi_dot_ref", "lambda_2", "v_slip"]:
        assert f"<code>{name}</code>" in page, name


def help_options(*command):
    exe = ROOT / "target" / "release" / "wheelbot"
    r = subprocess.run([str(exe), *command, "--help"], capture_output=True, text=True, timeout=60, check=True)
    # The options' own lines, not the words of a description.
    options = re.findall(r"^\s+(?:-\w, )?(--[a-z][a-z0-9-]+)", r.stdout, re.M)
    return set(options) - {"--help", "--version"}


@pytest.mark.parametrize("command", ["simulate", "compare", "optimize", "sweep"])
def test_the_command_line_chapter_names_every_option(command):
    text = (ROOT / "docs" / "src" / "cli.md").read_text()
    # The global ones (-q, -v) in the common part, the others in the
    # command's own section.
    common = text.split("## `simulate`", 1)[0]
    missing = sorted(o for o in help_options() if o not in common)
    assert not missing, f"docs/src/cli.md, common behaviour, lacks {missing}"
    section = text.split(f"## `{command}`", 1)[1].split("\n## ", 1)[0]
    missing = sorted(o for o in help_options(command) - help_options() if o not in section)
    assert not missing, f"docs/src/cli.md, section {command}, lacks {missing}"


def readme():
    return (ROOT / "README.md").read_text()


def test_the_readme_is_a_short_front_door():
    lines = readme().splitlines()
    assert 150 <= len(lines) <= 250, f"README.md has {len(lines)} lines"


def test_the_readmes_two_commands_are_what_ci_and_the_main_job_run():
    text = readme()
    first = re.search(r"```sh\n(.*?)```", text, re.S).group(1)
    commands = [line.split("#")[0].strip() for line in first.splitlines() if line.strip()]
    assert commands == ["scripts/vertical-jump.sh", "scripts/test.sh"], commands
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()
    assert ci[-1].strip() == "exec scripts/test.sh", "CI's last step is the README's test command"
    main_job = (ROOT / "scripts" / "vertical-jump.sh").read_text()
    assert "simulate --reference vertical-jump" in main_job and "-p fmu" in main_job


def slug(heading):
    """The anchor mdBook and GitHub give a heading."""
    h = "".join(c for c in heading.strip().lower() if c.isalnum() or c in "-_ ")
    return h.replace(" ", "-")


def anchors(md):
    out, fence = set(), False
    for line in md.read_text().splitlines():
        if line.startswith("```"):
            fence = not fence
        elif not fence and line.startswith("#"):
            out.add(slug(line.lstrip("#")))
    return out


def test_the_readmes_links_resolve_inside_the_repository():
    bad = []
    for text, target in re.findall(r"!?\[([^\]]*)\]\(([^)\s]+)\)", readme()):
        u = urllib.parse.urlsplit(target)
        if u.scheme:
            if u.hostname not in ALLOWED_HOSTS:
                bad.append(f"{target}: leaves the repository")
            continue
        path = ROOT / u.path if u.path else ROOT / "README.md"
        if not path.exists():
            bad.append(f"{target}: no such file")
        elif u.fragment and path.suffix == ".md" and u.fragment not in anchors(path):
            bad.append(f"{target}: no heading #{u.fragment}")
    assert not bad, "\n".join(bad)


def test_nothing_in_the_repository_refers_to_files_outside_it():
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    pattern = re.compile(r"\.\./shared|shared/(MODEL|INTERFACE|seed)|\bMODEL\.md|\bINTERFACE\.md")
    hits = []
    for f in files:
        p = ROOT / f
        if p.suffix in (".png", ".fmu", ".lock") or not p.is_file():
            continue
        try:
            for i, line in enumerate(p.read_text().splitlines(), 1):
                if pattern.search(line) and f != "tests/python/test_docs.py":
                    hits.append(f"{f}:{i}: {line.strip()}")
        except UnicodeDecodeError:
            continue
    assert not hits, "\n".join(hits)
