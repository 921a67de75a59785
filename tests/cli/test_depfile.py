"""Depfiles read by GNU make itself: names through make (issue 24, "depfiles that run code").

A generated corpus of file names (every ASCII punctuation character but ``/``, space, tab,
control characters and non-ASCII ones, at the start, middle and end of a name and alone,
and names built to inject a recipe, an assignment or a special target) is written by our
code into depfiles, as outputs (targets), as inputs (prerequisites) and as files found
through the inputs (prerequisites with an empty ``-MP`` rule), and each name is either
refused with an ``InputError`` naming its character, or read back by make as the same file:
nothing is executed (no canary file), each target depends on exactly its own files (up to
date, then out of date after those, and only those, are touched) and a deleted found file
does not stop make. A hypothesis property draws random names from the same alphabet, and a
few runs of the command line check OBJs whose material libraries hold the characters.

Many names go through one Makefile and a few make runs (one per bit of the rules' numbers):
make prints each remade target and its prerequisites as make names them (``$(file)``,
no shell), so a rule that is read wrong shows.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import string
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import examples, write_obj
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from inprocess import run_cli

from polyshade_cli import shapes
from polyshade_cli.cli.depfile import (
    check_depfile_paths,
    depfile_text,
    group_problem,
    make_escaped,
    make_name,
    make_problem,
    write_depfile,
)
from polyshade_cli.errors import InputError


def gnu_make() -> str | None:
    """The ``make`` on PATH if it is GNU make (the depfile syntax is GNU make's)."""
    found = shutil.which("make")
    if found is None:
        return None
    version = subprocess.run([found, "--version"], capture_output=True, text=True).stdout
    return found if version.startswith("GNU Make") else None


MAKE = gnu_make()
pytestmark = pytest.mark.skipif(MAKE is None, reason="needs GNU make on PATH")

# make's own variables would change how the make we start reads its Makefile (make test
# passes -j and its jobserver down)
MAKE_ENV = {k: v for k, v in os.environ.items()
            if k not in ("MAKEFLAGS", "MFLAGS", "GNUMAKEFLAGS", "MAKELEVEL", "MAKEFILES")}
CHARS = [*string.punctuation.replace("/", ""), " ", "\t", "\x01", "\x0b", "\x7f", "é", "中",
         "😀", "\u00a0", "\u2028", "\udcff"]  # \udcff: the byte 0xff, not UTF-8
# names built to inject something, or to meet a rule of make's
CRAFTED = ["ico.obj;touch${IFS}PWNED;x.obj", "$(shell touch PWNED)", "`touch PWNED`",
           "a=b.obj", "a:=b", "a::=b", "a+=b", "a?=b", "a!=b", "a|b c.obj", "a b",
           "%.png", "a%b%", "*", "[ab]", "a(b)", "(b)", "lib.a(m.o)", "~root", "~/x", "./~x",
           ".PHONY", ".SECONDEXPANSION", "./.ONESHELL", ".c.o", "-x", "--x", "x&", "& y",
           "a::b", "a\\b", "x \\", "$$", "$@", "#", "a#b", "\tx", "x\n", "x\r", "a\\ b"]
SEPARATOR = "\t"  # between a target and its prerequisites in make's log: refused in names


def corpus() -> list[str]:
    """Each of ``CHARS`` at the start, middle and end of a name and alone (``.`` alone is
    the folder), and the ``CRAFTED`` names."""
    names = [name for c in CHARS for name in (c + "x", "x" + c + "y", "x" + c, c)]
    return list(dict.fromkeys(n for n in [*names, *CRAFTED] if n not in (".", "..")))


@dataclass(frozen=True)
class Rule:
    """One depfile: its targets (outputs), inputs and files found through the inputs."""

    targets: tuple[str, ...]
    inputs: tuple[str, ...] = ()
    found: tuple[str, ...] = ()

    @property
    def prerequisites(self) -> tuple[str, ...]:
        return (*self.inputs, *self.found)


def refusal(rule: Rule) -> str | None:
    """The problem make has with one of ``rule``'s paths, or with two of them read as an
    archive group (``group_problem``), or None."""
    problems = [make_problem(p, target) for p, target in
                [*((t, True) for t in rule.targets), *((i, False) for i in rule.inputs),
                 *((f, True) for f in rule.found)]]
    groups = [group_problem(rule.targets), group_problem(list(dict.fromkeys(
        rule.prerequisites)))]
    problems += [group[1] for group in groups if group is not None]
    return next((p for p in problems if p is not None), None)


def stamp(folder: Path, names, seconds: float) -> None:
    for name in names:
        os.utime(folder / name, ns=(int(seconds * 1e9),) * 2)


def make_remade(folder: Path, goals: list[str]) -> dict[str, str]:
    """Run make on ``goals`` in ``folder``: each target remade and its prerequisites
    (``$^``), as make names them. Make must succeed without a word on stderr."""
    (folder / "log").unlink(missing_ok=True)
    # -r: no built-in rules, which would make x from x.y with yacc as for any name; goals
    # as ./NAME: make takes a goal as it is but for a leading ./, which it drops (a goal
    # "-" after others, even after --, would be skipped)
    proc = subprocess.run([MAKE, "-s", "-r", *(f"./{goal}" for goal in goals)], cwd=folder,
                          capture_output=True, env=MAKE_ENV, timeout=60)
    assert proc.returncode == 0 and proc.stderr == b"", proc.stderr.decode(errors="replace")
    if not (folder / "log").exists():
        return {}
    lines = (folder / "log").read_bytes().decode("utf-8", "surrogateescape").split("\n")
    return dict(line.split(SEPARATOR) for line in lines if line)


def named(rules: list[Rule]) -> dict[str, str]:
    """What ``make_remade`` gives when it remakes the targets of ``rules``: make's names
    of the targets and their prerequisites (``make_name``)."""
    return {make_name(t): " ".join(make_name(p) for p in rule.prerequisites)
            for rule in rules for t in rule.targets}


def write_rules(folder: Path, rules: list[Rule]) -> list[Path]:
    """Write each rule's depfile into ``folder`` with ``write_depfile``."""
    depfiles = []
    for i, rule in enumerate(rules):
        depfiles.append(folder / f"dep{i}.d")
        write_depfile(depfiles[-1], rule.targets, rule.inputs, rule.found)
    return depfiles


def check_make_reads_back(folder: Path, rules: list[Rule], depfiles: list[Path]) -> None:
    """Check with make that the ``depfiles`` (one per rule, already written) are read back
    as ``rules``: every file of the rules exists in ``folder`` (made here); nothing is run
    but the Makefile's log; all is up to date, then touching the prerequisites of the
    rules numbered with a given bit set remakes exactly their targets (for every bit);
    deleting their found files does not stop make and remakes exactly those targets. The
    targets are make's goals, given on its command line, where it takes names as they
    are: a target the depfile spells wrong is not the goal, and is not remade."""
    base = time.time() - 1000
    targets = [t for rule in rules for t in rule.targets]
    prerequisites = [p for rule in rules for p in rule.prerequisites]
    for name in [*targets, *prerequisites]:
        (folder / name).write_bytes(b"")
    stamp(folder, prerequisites, base)
    stamp(folder, targets, base + 10)
    log = f"$(file >>log,$@{SEPARATOR}$^)"
    (folder / "Makefile").write_text(
        "".join(f"{make_escaped(t, target=True)}:\n\t{log}\n" for t in targets)
        + "".join(f"include {d.name}\n" for d in depfiles),
        encoding="utf-8", errors="surrogateescape")
    stamp(folder, ["Makefile", *(d.name for d in depfiles)], base - 10)
    before = set(os.listdir(folder))
    assert make_remade(folder, targets) == {}
    numbered = list(enumerate(rules, start=1))  # 0 would be in no subset
    for bit in range(max(1, len(rules).bit_length())):
        subset = [rule for n, rule in numbered if n >> bit & 1]
        stamp(folder, [p for rule in subset for p in rule.prerequisites], base + 20)
        assert make_remade(folder, targets) == named(subset)
        stamp(folder, prerequisites, base)
        gone = [f for rule in subset for f in rule.found]
        if not gone:
            continue
        for name in gone:
            (folder / name).unlink()
        assert make_remade(folder, targets) == named([r for r in subset if r.found])
        for name in gone:
            (folder / name).write_bytes(b"")
        stamp(folder, gone, base)
    assert set(os.listdir(folder)) - {"log"} == before - {"log"}  # no canary, no PWNED


def role_rules(names: list[str], role: str) -> list[Rule]:
    """One rule per name, the name as an output, an input or a found file of a rule whose
    other files have plain names."""
    return [{"output": Rule((name,), inputs=(f"in{i}",)),
             "input": Rule((f"out{i}",), inputs=(name,)),
             "found": Rule((f"out{i}",), found=(name,))}[role] for i, name in enumerate(names)]


def assert_refused(folder: Path, rule: Rule, problem: str) -> None:
    """``write_depfile`` and ``check_depfile_paths`` refuse ``rule`` with one line naming a
    character of one of its paths, and write nothing."""
    depfile = folder / "refused.d"
    with pytest.raises(InputError) as refused:
        write_depfile(depfile, rule.targets, rule.inputs, rule.found)
    message = str(refused.value)
    assert problem in message and "\n" not in message and not depfile.exists()
    assert any(problem.startswith(repr(c)) for p in [*rule.targets, *rule.prerequisites]
               for c in p), problem
    with pytest.raises(InputError, match=f"^--depfile {re.escape(str(depfile))}: "):
        check_depfile_paths(depfile, rule.targets, rule.inputs, rule.found)


@pytest.mark.parametrize("role", ["output", "input", "found"])
def test_every_name_of_the_corpus_is_refused_or_read_back_by_make(tmp_path, role):
    """Each corpus name as ``role``: refused naming its character, or read back by make as
    the same file (``check_make_reads_back``)."""
    rules = role_rules(corpus(), role)
    kept = [rule for rule in rules if refusal(rule) is None]
    for rule in rules:
        if (problem := refusal(rule)) is not None:
            assert_refused(tmp_path, rule, problem)
    check_make_reads_back(tmp_path, kept, write_rules(tmp_path, kept))


def test_names_share_rules_with_others_and_continued_lines(tmp_path):
    """Several corpus names in one rule (three targets, two inputs, two found files, the
    prerequisites on continued lines), as ``polyshade render`` writes for a batch."""
    names = [n for n in corpus() if make_problem(n, target=True) is None]
    rules = [Rule(tuple(names[i:i + 3]), tuple(names[i + 3:i + 5]), tuple(names[i + 5:i + 7]))
             for i in range(0, len(names) - 6, 7)]
    check_make_reads_back(tmp_path, rules, write_rules(tmp_path, rules))


# names that may start or end an archive group, {} a tag that keeps each name its own
OPENING = ["{}(b", "{}(", "({}", "./({}", "d/({}", "({}(b", "part {} (1).obj", "{}$(b",
           "{}(b c"]
CLOSING = ["{})", "{} c)", "({})", "{}(c)", "{}()"]


def group_rules() -> list[Rule]:
    """Rules of two or three names that make may read as an archive group: each of
    ``OPENING`` with each of ``CLOSING``, before and after it, as targets, as inputs, as
    an input and a found file and as found files with a plain name between them (the
    prerequisites on continued lines); every name its own."""
    shapes_ = [lambda o, c, k: Rule((o, c), inputs=(f"i{k}",)),
               lambda o, c, k: Rule((c, o), inputs=(f"i{k}",)),
               lambda o, c, k: Rule((f"t{k}",), inputs=(o, c)),
               lambda o, c, k: Rule((f"t{k}",), inputs=(c,), found=(o,)),
               lambda o, c, k: Rule((f"t{k}",), inputs=(o,), found=(c,)),
               lambda o, c, k: Rule((f"t{k}",), found=(o, f"p{k}", c))]
    pairs = [(o, c, shape) for o in OPENING for c in CLOSING for shape in shapes_]
    return [shape(o.format(f"o{k}"), c.format(f"c{k}"), k)
            for k, (o, c, shape) in enumerate(pairs)]


def test_names_make_reads_as_an_archive_group_are_refused_and_others_read_back(tmp_path):
    """Several names in one rule that make may read as an archive group (``a(b c)`` is
    ``a(b) a(c)``): a name with a ``(`` after its first character, not ending in ``)``,
    and a later one of the same list ending in ``)`` are refused, naming the ``(``; every
    other rule of them is read back by make as its files (``check_make_reads_back``)."""
    (tmp_path / "d").mkdir()
    rules = group_rules()
    kept = [rule for rule in rules if refusal(rule) is None]
    for rule in rules:
        if (problem := refusal(rule)) is not None:
            assert_refused(tmp_path, rule, problem)
    assert 0 < len(kept) < len(rules)
    assert all(group_problem(r.targets) is None and group_problem(r.prerequisites) is None
               for r in kept)
    check_make_reads_back(tmp_path, kept, write_rules(tmp_path, kept))


def test_make_reads_a_refused_group_as_archive_members_however_escaped(tmp_path):
    """The review's MTL libraries ``a(b.mtl`` and ``c)`` (``mtllib a(b.mtl c)``) in one
    rule, as they were written, or with their parentheses behind backslashes: make stops,
    finding no rule for the archive member ``a(b.mtl)`` (or ``a\\(b.mtl)``)."""
    for name in ("a(b.mtl", "c)", "out"):
        (tmp_path / name).write_bytes(b"")
    for written, member in (("a(b.mtl c)", "a(b.mtl)"), ("a\\(b.mtl c\\)", "a\\(b.mtl)")):
        (tmp_path / "Makefile").write_text(f"out: \\\n  {written}\n")
        proc = subprocess.run([MAKE, "-r"], cwd=tmp_path, capture_output=True, text=True,
                              env=MAKE_ENV, timeout=60)
        assert proc.returncode == 2 and f"No rule to make target '{member}'" in proc.stderr
    assert group_problem(["a(b.mtl", "c)"]) == ("a(b.mtl", "'(' with 'c)' after it, ending "
                                               "in ')', would name archive members")


def test_the_issue_s_injection_is_refused_and_was_an_injection(tmp_path):
    """The issue's name: the escaping that was written made make run ``touch PWNED``; now
    the name is refused, naming the ``;``."""
    name = "ico.obj;touch${IFS}PWNED;x.obj"
    for file in ("ico.obj", name):
        (tmp_path / file).write_bytes(b"")
    (tmp_path / "Makefile").write_text(f"out.png: {name.replace('$', '$$')}\n\t@:\n")
    subprocess.run([MAKE, "-s"], cwd=tmp_path, capture_output=True, env=MAKE_ENV,
                   timeout=60)
    assert (tmp_path / "PWNED").exists()
    assert make_problem(name, target=False) == "';' would start a recipe"


NAMES = st.text(st.sampled_from([*CHARS, "a", "b", "."]), min_size=1, max_size=6).filter(
    lambda name: name not in (".", ".."))


@settings(max_examples=examples(100), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(NAMES, min_size=1, max_size=3, unique=True))
def test_random_names_are_refused_or_read_back_by_make(names):
    """Random names of punctuation, space, tab and non-ASCII characters, each as the found
    file of a rule and (after an ``o``) as an output: refused naming a character, or read
    back by make as the same files."""
    rules = [*(Rule((f"out{i}",), found=(n,)) for i, n in enumerate(names)),
             *(Rule((f"o{n}",), inputs=(f"in{i}",)) for i, n in enumerate(names))]
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        kept = []
        for rule in rules:
            if (problem := refusal(rule)) is not None:
                assert_refused(folder, rule, problem)
            else:
                kept.append(rule)
        event(f"{len(kept)} of {len(rules)} rules read back by make")
        if kept:
            check_make_reads_back(folder, kept, write_rules(folder, kept))


# parentheses, with what make reads around them (a space, a leading ./, $, |, %, #)
GROUP_NAMES = st.tuples(st.sampled_from(["", "./"]), st.text(
    st.sampled_from("()ab. $|%#"), min_size=1, max_size=5)).map("".join).filter(
    lambda name: name.removeprefix("./") not in (".", ".."))


@settings(max_examples=examples(60), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(GROUP_NAMES, min_size=2, max_size=4, unique_by=make_name))
def test_random_names_in_one_rule_are_refused_or_read_back_by_make(names):
    """Random names of parentheses and what make reads around them, in one rule: as its
    targets (after an ``o``) and as its input and found files: refused naming a character
    (alone or with another name as an archive group), or read back by make as the same
    files."""
    rule = Rule(tuple(dict.fromkeys(f"o{n.removeprefix('./')}" for n in names)),
                inputs=tuple(names[:1]), found=tuple(names[1:]))
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        problem = refusal(rule)
        event("refused" if problem else "read back by make")
        if problem is not None:
            assert_refused(folder, rule, problem)
        else:
            check_make_reads_back(folder, [rule], write_rules(folder, [rule]))


# --- the command line ---------------------------------------------------------------------


def obj_with_library(folder: Path, obj: str, library: str, texture: str) -> None:
    """An OBJ (an icosphere) naming its material library, which names a texture file."""
    v, f, _ = shapes.icosphere(1)
    path = write_obj(folder / obj, v, f)
    path.write_text(f"mtllib {library}\nusemtl red\n" + path.read_text())
    (folder / library).write_text(f"newmtl red\nKd 0.8 0.1 0.1\nmap_Kd {texture}\n")
    (folder / texture).write_bytes(b"not read")


def test_the_command_line_writes_a_depfile_make_reads_back(tmp_path):
    """An OBJ, its MTL and its texture named with make's special characters, rendered with
    --depfile into an output folder whose name holds them too: make reads the depfile
    back (the outputs depend on exactly the OBJ, the MTL and the texture; deleting the
    MTL and the texture does not stop make)."""
    obj, library, texture = "ico $%|&(1).obj", "m$(x)|b%c:é~.mtl", "t|%$#,.png"
    obj_with_library(tmp_path, obj, library, texture)
    outputs = ["out #:%|/ico-flat.png", "out #:%|/ico-phong.png"]
    proc = run_cli("render", obj, "-o", "out #:%|/ico-{shading}.png", "--shading",
                   "flat,phong", "--resolution", "16,12", "--quiet", "--depfile", "a.d",
                   cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    rule = Rule(tuple(outputs), inputs=(obj,), found=(library, texture))
    check_make_reads_back(tmp_path, [rule], [tmp_path / "a.d"])


@pytest.mark.parametrize(("args", "char"), [
    (["ico.obj;touch${IFS}PWNED;x.obj", "-o", "out/a.png"], "';'"),
    (["a=b.obj", "-o", "out/a.png"], "'='"),
    (["ico.obj", "-o", "out/a\tb.png"], "'\\t'"),
    (["m.obj", "-o", "out/a.png"], "';'"),  # its MTL, found after loading
])
def test_the_command_line_refuses_what_make_cannot_read_before_rendering(tmp_path, args,
                                                                         char):
    """A path make cannot read back (an input, an output, a material library found through
    the input) is one line naming it and its character, exit 2, before any folder is made
    or anything rendered or written."""
    v, f, _ = shapes.icosphere(1)
    for name in ("ico.obj;touch${IFS}PWNED;x.obj", "a=b.obj", "ico.obj"):
        write_obj(tmp_path / name, v, f)
    obj_with_library(tmp_path, "m.obj", "m;x.mtl", "t.png")
    before = set(os.listdir(tmp_path))
    proc = run_cli("render", *args, "--resolution", "16,12", "--depfile", "out/a.d",
                   cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith("polyshade: error: --depfile out/a.d: ") and char in (
        proc.stderr)
    assert set(os.listdir(tmp_path)) == before  # no out/, no image, no depfile


def test_files_found_through_a_symlinked_folder_and_dotdot_are_the_files_read(tmp_path):
    """A scene given as ``link/scene.toml`` (``link`` a symlink to ``real/sub``) naming
    ``../m.obj``: the render reads ``real/m.obj`` (not ``w/m.obj``, which a text-only
    ``..`` would name, a decoy here), and the depfile names it and its MTL as
    ``../real/...``, which make reads back (touching them remakes the output)."""
    real, work = tmp_path / "real", tmp_path / "w"
    (real / "sub").mkdir(parents=True)
    work.mkdir()
    (work / "link").symlink_to(real / "sub")
    v, f, _ = shapes.icosphere(1)
    write_obj(work / "m.obj", v, f)  # the decoy
    (real / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\n"
                                "f 1 2 3\n")
    (real / "m.mtl").write_text("newmtl red\nKd 1 0 0\n")
    (real / "sub" / "scene.toml").write_text('[[object]]\nmesh = "../m.obj"\n')
    proc = run_cli("render", "link/scene.toml", "-o", "o.png", "--resolution", "16,16",
                   "--depfile", "o.d", "--json", cwd=work)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["triangles"]["input"] == 1  # not the decoy's 80
    rule = Rule(("o.png",), inputs=("link/scene.toml",), found=("../real/m.obj",
                                                                "../real/m.mtl"))
    assert (work / "o.d").read_text() == depfile_text(rule.targets, rule.inputs, rule.found)
    check_make_reads_back(work, [rule], [work / "o.d"])


def test_hidden_files_found_in_the_working_folder_are_named_so_make_reads_them(tmp_path):
    """A scene's mesh ``.m.obj`` and its MTL ``.m.mtl`` in the working folder (which, as
    written, make would read as special targets in their empty rules): written as
    absolute paths, which make reads back as those files; a hidden file in a folder keeps
    its relative name."""
    (tmp_path / "sub").mkdir()
    obj_with_library(tmp_path, ".m.obj", ".m.mtl", "sub/.t.png")
    (tmp_path / "scene.toml").write_text('[[object]]\nmesh = ".m.obj"\n')
    proc = run_cli("render", "scene.toml", "-o", "o.png", "--resolution", "16,16",
                   "--depfile", "o.d", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    folder = os.path.realpath(tmp_path)
    rule = Rule(("o.png",), inputs=("scene.toml",), found=(f"{folder}/.m.obj",
                                                          f"{folder}/.m.mtl", "sub/.t.png"))
    assert (tmp_path / "o.d").read_text() == depfile_text(rule.targets, rule.inputs,
                                                          rule.found)
    check_make_reads_back(tmp_path, [rule], [tmp_path / "o.d"])
