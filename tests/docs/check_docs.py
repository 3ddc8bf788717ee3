#!/usr/bin/python3
"""tests/docs/check_docs.py --build BUILD_DIR [--source SRC_DIR] [--keep] [--only FILE,...]

The docs check (ctest: docs.check). Over README.md and docs/*.md it verifies:

1. Links. Every relative link `[text](target)` / `![alt](target)` resolves to an existing file,
   and its `#anchor` to a heading of the target page (GitHub's slugs). Every page docs/*.md that
   git tracks is linked from README.md.

2. Commands. Only fenced blocks marked ```sh hold commands (a command of ours in a fenced block of
   another kind is an error: it would escape this check).
   - A ```sh block is RUN: the block as one bash script (`set -eo pipefail`), in a scratch
     directory of its own page (the blocks of one page run in order in the same directory),
     with a bounded timeout (90 s, or `<!-- timeout: N -->` on the line before the fence).
     The scratch directory holds `build` (-> the build tree under test), a copy of `config/`,
     and links to the source tree's scripts/, tests/, examples/, include/, bench/, docs/, src/,
     idl/, cmake/; build/nodes is on PATH, so `csc-sim ...` and `build/nodes/csc-sim ...` both
     work. Nothing is written to the source tree.
   - A ```sh block preceded by `<!-- not run: REASON -->` (the reason is required) is VERIFIED
     instead: every simple command's executable exists (build/... in the build tree, scripts/...
     in the source tree, csc-* in build/nodes, anything else on PATH); every long option given
     to a csc-* tool appears in that tool's --help; every trial file it names exists and loads
     with the same --set overrides (a one-period csc-sim without recordings: the same loader and
     design checks every tool runs first); `ctest -R REGEX` matches at least one test of the
     build tree; source files it names exist. Words in capitals (TRIAL.yaml, PREFIX, NAME) or in
     <angle brackets> are placeholders and are not checked (they are counted in the summary).

The whole check runs in a fresh network namespace holding only `lo` (created here, removed at
the end; root needed): no command of the docs can start DDS discovery on a real interface.
Without root it verifies what needs no network (links, not-run blocks) and reports every run
block as SKIPPED with that reason, exiting 77 (ctest: skipped), never 0.

Exit 0: everything holds; 1: a link, command or verification failed (each printed with its
file and line); 2: bad usage; 77: run blocks skipped (no root).
"""
import argparse
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time

DEFAULT_TIMEOUT_S = 90
SKIP = 77
# Tools that take a trial file as their first positional argument.
TRIAL_TOOLS = {"csc-sim", "csc-launch", "csc-design", "csc-tune", "csc-estop", "csc-node", "csc-master",
               "csc-slave", "csc-operator", "csc-udp-peer", "csc-compare"}
# Options whose value is a file the command writes (never checked for existence).
OUTPUT_OPTIONS = {"--output", "--json", "--report", "--out", "--summary", "--prefix", "-o", "-B", "--build-dir"}
SOURCE_SUFFIXES = (".yaml", ".yml", ".py", ".md", ".cpp", ".hpp", ".h", ".c", ".txt", ".idl", ".cmake", ".svg")
SOURCE_PREFIXES = ("tests/", "examples/", "include/", "src/", "bench/", "docs/", "idl/", "cmake/", "fuzz/")
OURS = re.compile(r"^\s*(?:[\w-]+\$\s+)?(?:sudo\s+)?(?:build/|scripts/|bench/|csc-|ctest\b|cmake\b|\.ci/)")
PLACEHOLDER = re.compile(r"^(?:[A-Z][A-Z0-9_]*(?:\.[a-z]+)?|.*<[^>]*>.*|\.\.\.|…)$")
SHELL_OPS = {"&&", "||", ";", "|", "&"}


class Page:
    def __init__(self, path, rel):
        self.path, self.rel = path, rel
        with open(path, encoding="utf-8") as f:
            self.lines = f.read().split("\n")


class Report:
    def __init__(self):
        self.errors, self.skips, self.notes = [], [], []
        self.counts = {"links": 0, "run blocks": 0, "run commands": 0, "verified blocks": 0,
                       "verified commands": 0, "trial loads": 0, "placeholders": 0}

    def error(self, where, msg):
        self.errors.append(f"{where}: {msg}")
        print(f"FAIL {where}: {msg}", flush=True)

    def skip(self, where, msg):
        self.skips.append(f"{where}: {msg}")
        print(f"SKIPPED {where}: {msg}", flush=True)


# ---------------------------------------------------------------------------------------------
# Markdown structure

def blocks(page):
    """Fenced blocks: (line number of the fence, info string, body lines, marker text before)."""
    out, i, lines = [], 0, page.lines
    while i < len(lines):
        m = re.match(r"^(\s*)(```+|~~~+)\s*([^\s`]*)", lines[i])
        if not m:
            i += 1
            continue
        fence, info, start = m.group(2), m.group(3), i
        j = start - 1
        while j >= 0 and not lines[j].strip():
            j -= 1
        before = lines[j].strip() if j >= 0 else ""
        body = []
        i += 1
        while i < len(lines) and not lines[i].strip().startswith(fence[:3]):
            body.append(lines[i])
            i += 1
        out.append((start + 1, info, body, before))
        i += 1
    return out


def prose_lines(page):
    """(line number, text) outside fenced blocks, with inline code spans blanked."""
    in_code, out = False, []
    for n, line in enumerate(page.lines, 1):
        if re.match(r"^\s*(```|~~~)", line):
            in_code = not in_code
            continue
        if not in_code:
            out.append((n, re.sub(r"`[^`]*`", lambda m: " " * len(m.group(0)), line)))
    return out


def slug(heading, seen):
    s = heading.strip().lower()
    s = re.sub(r"<[^>]+>", "", s)
    s = re.sub(r"[^\w\- ]", "", s)
    s = s.replace(" ", "-")
    base, k = s, seen.get(s, 0)
    seen[base] = k + 1
    return base if k == 0 else f"{base}-{k}"


def anchors(page):
    seen, out, in_code = {}, set(), False
    for line in page.lines:
        if re.match(r"^\s*(```|~~~)", line):
            in_code = not in_code
            continue
        m = None if in_code else re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            out.add(slug(m.group(1).replace("`", ""), seen))
    return out


# ---------------------------------------------------------------------------------------------
# 1. Links

def check_links(pages, src, rep, tracked):
    by_path = {os.path.realpath(p.path): p for p in pages}
    readme_targets = set()
    for page in pages:
        base = os.path.dirname(page.path)
        for n, line in prose_lines(page):
            for m in re.finditer(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)", line):
                target = m.group(1)
                if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
                    continue
                rep.counts["links"] += 1
                where = f"{page.rel}:{n}"
                file_part, _, anchor = target.partition("#")
                dest = os.path.realpath(os.path.join(base, file_part)) if file_part else os.path.realpath(page.path)
                if not os.path.exists(dest):
                    rep.error(where, f"link '{target}': no file {os.path.relpath(dest, src)}")
                    continue
                if page.rel == "README.md":
                    readme_targets.add(dest)
                if anchor:
                    tp = by_path.get(dest)
                    if tp is None:
                        if dest.endswith(".md"):
                            tp = Page(dest, os.path.relpath(dest, src))
                        else:
                            rep.error(where, f"link '{target}': an anchor into a file that is not Markdown")
                            continue
                    if anchor not in anchors(tp):
                        rep.error(where, f"link '{target}': no heading '#{anchor}' in {tp.rel}")
    for page in pages:
        if page.rel.startswith("docs/") and page.rel in tracked and os.path.realpath(page.path) not in readme_targets:
            rep.error(page.rel, "this page is not linked from README.md")


# ---------------------------------------------------------------------------------------------
# 2. Commands

def logical_lines(body):
    """Joins backslash continuations; yields (offset of first line, text)."""
    out, cur, first = [], "", None
    for k, line in enumerate(body):
        if first is None:
            first = k
        if line.rstrip().endswith("\\"):
            cur += line.rstrip()[:-1] + " "
            continue
        cur += line
        if cur.strip() and not cur.strip().startswith("#"):
            out.append((first, cur))
        cur, first = "", None
    if cur.strip():
        out.append((first, cur))
    return out


def simple_commands(text):
    lex = shlex.shlex(text, posix=True, punctuation_chars=";&|")
    lex.whitespace_split = True
    lex.commenters = "#"
    words, cmds = [], []
    for tok in lex:
        if tok in SHELL_OPS or set(tok) <= set(";&|"):
            if words:
                cmds.append(words)
            words = []
        else:
            words.append(tok)
    if words:
        cmds.append(words)
    return cmds


class Tools:
    """--help of the csc-* tools, parsed once: long options and whether each takes a value."""

    def __init__(self, build):
        self.build, self.cache = build, {}

    def path(self, name):
        return os.path.join(self.build, "nodes", name)

    def options(self, exe):
        if exe not in self.cache:
            p = subprocess.run([exe, "--help"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=30)
            opts = {}
            for line in p.stdout.splitlines():
                m = re.match(r"^\s+(?:-\w,)?(--[\w-]+)(\{[^}]*\})?\s*(\S*)", line)
                if m:
                    typed = m.group(3)[:1].isupper() and not m.group(2)
                    opts[m.group(1)] = typed
            self.cache[exe] = (p.returncode, opts)
        return self.cache[exe]


def is_placeholder(word):
    return bool(PLACEHOLDER.match(word) or PLACEHOLDER.match(os.path.basename(word)))


def verify_command(words, where, ctx, rep):
    """Checks one simple command of a not-run block; returns nothing, reports errors."""
    work, src, build, tools = ctx["work"], ctx["src"], ctx["build"], ctx["tools"]
    if words and re.match(r"^[\w-]+\$$", words[0]):  # a prompt such as `left$`
        words = words[1:]
    while words and (re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", words[0]) or words[0] in ("sudo", "env", "nice")):
        words = words[1:]
    if not words:
        return
    rep.counts["verified commands"] += 1
    exe = words[0]
    if is_placeholder(exe):
        rep.counts["placeholders"] += 1
        return
    name = os.path.basename(exe)
    if "/" in exe:
        full = os.path.join(work, exe)
        if not (os.path.isfile(full) and os.access(full, os.X_OK)):
            rep.error(where, f"'{exe}': no such executable (in {'the build tree' if exe.startswith('build/') else 'the source tree'})")
            return
    elif name.startswith("csc-"):
        full = tools.path(name)
        if not os.path.isfile(full):
            rep.error(where, f"'{exe}': not in {build}/nodes")
            return
    else:
        full = shutil.which(exe)
        if full is None:
            rep.error(where, f"'{exe}': not found on PATH")
            return
    args = words[1:]
    if name == "ctest":
        regexes = [args[k + 1] for k, a in enumerate(args[:-1]) if a == "-R"]
        for rx in regexes:
            p = subprocess.run(["ctest", "--test-dir", build, "-N", "-R", rx], stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True, timeout=60)
            m = re.search(r"Total Tests:\s*(\d+)", p.stdout)
            if not m or int(m.group(1)) == 0:
                rep.error(where, f"'ctest -R {rx}' matches no test of {build}")
        return
    values_of = set()
    positional, sets, sets_csc, sets_base = [], [], [], []
    if name.startswith("csc-") and "/" not in name:
        rc, opts = tools.options(full)
        if rc != 0 or not opts:
            rep.error(where, f"'{name} --help' failed (exit {rc})")
            return
        k = 0
        while k < len(args):
            a = args[k]
            if a.startswith("--"):
                opt, eq, val = a.partition("=")
                if opt not in opts:
                    rep.error(where, f"'{name}' has no option {opt} (see {name} --help)")
                    k += 1
                    continue
                if opts[opt] and not eq:
                    k += 1
                    val = args[k] if k < len(args) else ""
                    values_of.add(k)
                if opt == "--set":
                    sets.append(val)
                elif opt == "--set-csc":
                    sets_csc.append(val)
                elif opt == "--set-baseline":
                    sets_base.append(val)
                elif opt in OUTPUT_OPTIONS:
                    pass
            elif not a.startswith("-"):
                positional.append(a)
            k += 1
    else:
        for k, a in enumerate(args):
            if a in OUTPUT_OPTIONS:
                values_of.add(k + 1)
        positional = [a for k, a in enumerate(args) if k not in values_of and not a.startswith("-")]
    # files the command reads
    for a in positional:
        if is_placeholder(a) or a.startswith("runs/") or "$" in a:
            if is_placeholder(a):
                rep.counts["placeholders"] += 1
            continue
        if a.endswith(SOURCE_SUFFIXES) or a.startswith(SOURCE_PREFIXES):
            if not os.path.exists(os.path.join(work, a)):
                rep.error(where, f"'{a}': no such file")
    # trial files load with the command's overrides
    if name in TRIAL_TOOLS and positional:
        trials = [(positional[0], sets + sets_csc)]
        if name == "csc-compare":
            trials.append((positional[1] if len(positional) > 1 else positional[0], sets + sets_base))
        for trial, overrides in trials:
            if is_placeholder(trial):
                continue
            if any("$" in o for o in overrides):  # a shell variable set earlier in the block
                rep.counts["placeholders"] += 1
                overrides = [o for o in overrides if "$" not in o]
            key = (trial, tuple(overrides))
            if key in ctx["loaded"]:
                continue
            ctx["loaded"].add(key)
            rep.counts["trial loads"] += 1
            argv = [tools.path("csc-sim"), trial, "--no-record", "--no-report", "--duration", "0.001"]
            for s in overrides:
                argv += ["--set", s]
            try:
                p = subprocess.run(argv, cwd=work, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                   timeout=120)
                if p.returncode != 0:
                    tail = " | ".join(p.stdout.strip().splitlines()[-3:])
                    rep.error(where, f"trial '{trial}' with {overrides or 'no overrides'} does not load "
                                     f"(exit {p.returncode}): {tail}")
            except subprocess.TimeoutExpired:
                rep.error(where, f"trial '{trial}': loading took more than 120 s")


def scratch(src, build, root, name):
    work = os.path.join(root, re.sub(r"[^\w.-]", "_", name))
    os.makedirs(work)
    os.symlink(build, os.path.join(work, "build"))
    shutil.copytree(os.path.join(src, "config"), os.path.join(work, "config"), symlinks=True)
    for d in ("scripts", "tests", "examples", "include", "bench", "docs", "src", "idl", "cmake", "fuzz", ".ci"):
        if os.path.exists(os.path.join(src, d)):
            os.symlink(os.path.join(src, d), os.path.join(work, d))
    return work


def run_block(body, where, work, build, timeout, rep):
    rep.counts["run blocks"] += 1
    rep.counts["run commands"] += len(logical_lines(body))
    script = "set -eo pipefail\n" + "\n".join(body) + "\n"
    env = dict(os.environ)
    env["PATH"] = os.path.join(build, "nodes") + os.pathsep + env.get("PATH", "")
    env.pop("CSC_DEVICE_PLUGIN_PATH", None)
    env["HOME"] = work
    t0 = time.monotonic()
    print(f"run  {where} ({len(body)} lines, timeout {timeout} s)", flush=True)
    try:
        p = subprocess.run(["/bin/bash", "-c", script], cwd=work, env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True, timeout=timeout, start_new_session=True)
        code, out = p.returncode, p.stdout
    except subprocess.TimeoutExpired as e:
        code, out = "timeout", (e.stdout or b"").decode(errors="replace") if isinstance(e.stdout, bytes) else (e.stdout or "")
    dt = time.monotonic() - t0
    if code != 0:
        tail = "\n    ".join(out.strip().splitlines()[-15:])
        rep.error(where, f"block exited {code} after {dt:.1f} s; last lines:\n    {tail}")
    else:
        print(f"     ok in {dt:.1f} s", flush=True)


def check_commands(pages, ctx, rep, can_run, why_not):
    for page in pages:
        work = None
        for line_no, info, body, before in blocks(page):
            where = f"{page.rel}:{line_no}"
            if info != "sh":
                for k, line in enumerate(body):
                    if OURS.match(line) and info not in ("yaml", "yml"):
                        rep.error(f"{page.rel}:{line_no + 1 + k}", f"a command in a ```{info or '(untagged)'} block: "
                                  "commands go in ```sh blocks (run, or `<!-- not run: reason -->`)")
                continue
            m = re.match(r"^<!--\s*not run\s*:?\s*(.*?)\s*-->$", before)
            if m:
                if len(m.group(1)) < 10:
                    rep.error(where, "`<!-- not run: ... -->` needs its reason written out")
                rep.counts["verified blocks"] += 1
                vwork = ctx["verify_work"]
                for k, text in logical_lines(body):
                    try:
                        cmds = simple_commands(text)
                    except ValueError as e:
                        rep.error(f"{page.rel}:{line_no + 1 + k}", f"cannot parse: {e}")
                        continue
                    for words in cmds:
                        verify_command(words, f"{page.rel}:{line_no + 1 + k}", dict(ctx, work=vwork), rep)
                continue
            if not can_run:
                rep.skip(where, f"run block not run: {why_not}")
                continue
            t = re.match(r"^<!--\s*timeout:\s*(\d+)\s*-->$", before)
            if work is None:
                work = scratch(ctx["src"], ctx["build"], ctx["root"], page.rel)
            run_block(body, where, work, ctx["build"], int(t.group(1)) if t else DEFAULT_TIMEOUT_S, rep)


# ---------------------------------------------------------------------------------------------

def in_private_netns(argv):
    ns = "csc-docs-%d" % os.getpid()
    subprocess.run(["ip", "netns", "add", ns], check=True)
    try:
        subprocess.run(["ip", "netns", "exec", ns, "ip", "link", "set", "lo", "up"], check=True)
        return subprocess.call(["ip", "netns", "exec", ns, sys.executable, os.path.abspath(__file__), "--in-netns"] + argv)
    finally:
        subprocess.run(["ip", "netns", "del", ns])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", required=True, help="build tree whose binaries the docs' commands use")
    ap.add_argument("--source", default=os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    ap.add_argument("--keep", action="store_true", help="keep the scratch directories")
    ap.add_argument("--only", default="", help="comma-separated pages to check (default: README.md and docs/*.md)")
    ap.add_argument("--in-netns", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    src, build = os.path.realpath(args.source), os.path.realpath(args.build)
    if not os.path.isdir(os.path.join(build, "nodes")):
        print(f"check_docs: {build} is not a build tree (no nodes/)")
        return 2
    can_run, why_not = True, ""
    if not args.in_netns:
        if os.geteuid() == 0 and shutil.which("ip"):
            return in_private_netns(sys.argv[1:])
        can_run, why_not = False, "not root: no private network namespace for commands that may start DDS"
    t0 = time.monotonic()
    names = ["README.md"] + sorted("docs/" + f for f in os.listdir(os.path.join(src, "docs")) if f.endswith(".md"))
    pages = [Page(os.path.join(src, n), n) for n in names]
    p = subprocess.run(["git", "-C", src, "ls-files", "docs"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    tracked = set(p.stdout.split()) if p.returncode == 0 else {n for n in names if n.startswith("docs/")}
    rep = Report()
    root = tempfile.mkdtemp(prefix="csc-docs-")
    try:
        ctx = {"src": src, "build": build, "root": root, "tools": Tools(build), "loaded": set()}
        ctx["verify_work"] = scratch(src, build, root, "verify")
        check_links(pages, src, rep, tracked)
        check_commands([pg for pg in pages if not args.only or pg.rel in args.only.split(",")], ctx, rep, can_run,
                       why_not)
    finally:
        if args.keep:
            print(f"check_docs: scratch directories kept in {root}")
        else:
            shutil.rmtree(root, ignore_errors=True)
    c = rep.counts
    print(f"\ncheck_docs: {len(pages)} pages, {c['links']} relative links; {c['run blocks']} blocks run "
          f"({c['run commands']} commands); {c['verified blocks']} not-run blocks verified ({c['verified commands']} "
          f"commands, {c['trial loads']} trial loads, {c['placeholders']} placeholders); "
          f"{time.monotonic() - t0:.0f} s")
    if rep.errors:
        print(f"check_docs: {len(rep.errors)} FAILED:\n  " + "\n  ".join(e.splitlines()[0] for e in rep.errors))
        return 1
    if rep.skips:
        print(f"check_docs: {len(rep.skips)} SKIPPED ({why_not})")
        return SKIP
    print("check_docs: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
