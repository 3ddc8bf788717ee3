"""What the browser tests share: headless Chromium (Debian's chromium, chromium-driver and
python3-selenium), a csc-launch with its dashboard, waiting, and the check of what the page drew
against a node's own CSV recording.

Every test runs its trial inside network namespaces it creates (and removes, even on failure):
the trial's DDS traffic and anything Chromium might send never reach the machine's interfaces.
"""
import bisect
import csv
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time


def require_browser():
    """Exits (a failure, loudly) when what the tests need is not installed."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        sys.exit("FAIL: python3-selenium is missing (scripts/setup installs it)")
    for exe in ("/usr/bin/chromedriver", "/usr/bin/chromium"):
        if not os.access(exe, os.X_OK):
            sys.exit("FAIL: %s is missing (scripts/setup installs chromium and chromium-driver)" % exe)


def in_private_netns(script, argv):
    """Re-runs `script` in a fresh network namespace holding only lo; returns its exit code.
    Whatever is left in the namespace afterwards (only this test's processes can be there) is
    killed before the namespace is deleted."""
    ns = "csc-browser-%d" % os.getpid()
    subprocess.run(["ip", "netns", "add", ns], check=True)
    try:
        subprocess.run(["ip", "netns", "exec", ns, "ip", "link", "set", "lo", "up"], check=True)
        return subprocess.call(["ip", "netns", "exec", ns, sys.executable, os.path.abspath(script), "--in-netns"] + argv)
    finally:
        kill_netns_processes(ns)
        subprocess.run(["ip", "netns", "del", ns])


def netns_pids(ns):
    out = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def kill_netns_processes(ns):
    """SIGKILLs every process in namespace `ns` (one this test created: only its processes run
    there) and waits until none is left (bounded)."""
    for _ in range(50):
        pids = [p for p in netns_pids(ns) if p != os.getpid()]
        if not pids:
            return
        for p in pids:
            try:
                os.kill(p, signal.SIGKILL)
            except ProcessLookupError:
                pass
        time.sleep(0.1)
    print("warning: processes still in namespace %s: %r" % (ns, netns_pids(ns)), file=sys.stderr)


def interfaces():
    """The network interfaces of the current namespace."""
    return sorted(os.listdir("/sys/class/net"))


def read_csv(path, columns=None):
    """A recording's column names and rows (floats; "" and nan as NaN); with `columns`, only
    those are converted (the others stay None: a slave's 60 s at 1 kHz reads in a second)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    cols = rows[0]
    keep = range(len(cols)) if columns is None else sorted({0} | {cols.index(c) for c in columns})
    num = lambda v: float(v) if v not in ("", "nan") else math.nan  # noqa: E731
    data = []
    for r in rows[1:]:
        if len(r) != len(cols):
            continue
        out = [None] * len(cols)
        for k in keep:
            out[k] = num(r[k])
        data.append(out)
    return cols, data


def browser(profile, size="1500,1400"):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    o = webdriver.ChromeOptions()
    for a in ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=" + size,
              "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync",
              "--disable-extensions", "--user-data-dir=" + profile]:
        o.add_argument(a)
    o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=o)


def console_errors(driver):
    return [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]


def wait_for(what, predicate, timeout_s, step_s=0.2):
    end = time.monotonic() + timeout_s
    last = None
    while time.monotonic() < end:
        last = predicate()
        if last:
            return last
        time.sleep(step_s)
    raise AssertionError("timed out after %.0f s waiting for %s (last: %r)" % (timeout_s, what, last))


class Trial:
    """csc-launch (with --dashboard on a free port unless dashboard=False), in its own process
    group (ended on close). `prefix`: the command runs under it (e.g. ip netns exec NS)."""

    def __init__(self, bin_dir, trial_file, out, extra_args=(), dashboard=True, prefix=(), duration_s=90):
        self.out = out
        shutil.rmtree(self.out, ignore_errors=True)  # an earlier run's recordings are never compared
        os.makedirs(self.out)
        cmd = list(prefix) + [os.path.join(bin_dir, "csc-launch"), trial_file, "--no-live", "--output=" + self.out,
                              "--set", "trial.duration_s=%g" % duration_s]
        if dashboard:
            cmd += ["--dashboard", "0"]
        cmd += list(extra_args)
        self.log = open(os.path.join(self.out, "launch.out"), "w+")
        self.log.write("$ %s\n" % " ".join(cmd))
        self.log.flush()
        self.proc = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)
        self.url = wait_for("the dashboard's address", self._url, 60) if dashboard else None

    def output(self):
        self.log.flush()
        with open(self.log.name) as f:
            return f.read()

    def _url(self):
        m = re.search(r"dashboard at (http://127\.0\.0\.1:\d+/)", self.output())
        if self.proc.poll() is not None and not m:
            raise AssertionError("csc-launch exited with %s before serving:\n%s" % (self.proc.returncode, self.output()))
        return m.group(1) if m else None

    def launcher_pid(self):
        """The csc-launch process itself (under `prefix`, a child of the Popen'ed command:
        ip netns exec execs, so it is that process)."""
        return self.proc.pid

    def node_pid(self, exe):
        """PID of the launcher's child running `exe` (e.g. csc-slave)."""
        out = subprocess.run(["pgrep", "-P", str(self.launcher_pid()), "-x", exe], capture_output=True, text=True).stdout
        pids = [int(p) for p in out.split()]
        if len(pids) != 1:
            raise AssertionError("expected one %s child of csc-launch, found %r" % (exe, pids))
        return pids[0]

    def children(self):
        out = subprocess.run(["pgrep", "-P", str(self.launcher_pid())], capture_output=True, text=True).stdout
        return [int(p) for p in out.split()]

    def wait(self, timeout_s):
        return self.proc.wait(timeout=timeout_s)

    def close(self):
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self.log.close()


class Page:
    """The dashboard as the browser shows it (window.cscDashboard, the node table)."""

    def __init__(self, driver, shots_dir):
        self.driver = driver
        self.shots_dir = shots_dir

    def js(self, script):
        return self.driver.execute_script("return " + script)

    def blank(self):
        """Leaves the previous page; its console messages are read (and dropped) here."""
        self.driver.get("about:blank")
        self.driver.get_log("browser")

    def shot(self, name):
        path = os.path.join(self.shots_dir, name + ".png")
        self.driver.save_screenshot(path)
        return path

    def open(self, url, nodes, engaged=None, timeout_s=60):
        """Opens `url`, waits for its events and for every node of `engaged` (default: all of
        `nodes`, [] for none) to show engaged at once; checks that the page lists exactly `nodes`."""
        self.blank()
        self.driver.get(url)
        wait_for("events on the page", lambda: self.js("window.cscDashboard && window.cscDashboard.events > 3"), timeout_s)
        listed = self.js("window.cscDashboard.trial.nodes.map((n) => n.name)")
        if sorted(listed) != sorted(nodes):
            raise AssertionError("the page lists nodes %r, the trial has %r" % (listed, nodes))
        engaged = nodes if engaged is None else engaged
        if engaged:
            wait_for("%s engaged on the page" % ", ".join(engaged),
                     lambda: all(s == "engaged" for s in self.states(engaged).values()) and self.states(engaged),
                     timeout_s)

    def wait_each_engaged(self, nodes, timeout_s):
        """Waits until the page's table has shown each of `nodes` engaged (not necessarily all
        at once); returns {node: trial time of its status when first seen engaged}."""
        seen = {}

        def poll():
            for n, s in self.states(nodes).items():
                if s == "engaged" and n not in seen:
                    seen[n] = self.cell(n, "time")
            return len(seen) == len(nodes)
        try:
            wait_for("each node engaged on the page", poll, timeout_s, step_s=0.05)
        except AssertionError:
            raise AssertionError("in %.0f s the page showed engaged only %r of %r (states now: %r)" % (
                timeout_s, sorted(seen), nodes, self.states(nodes)))
        return seen

    def states(self, nodes=None):
        """What the page's table shows as each node's state (the badge's text)."""
        got = self.js("Object.fromEntries([...document.querySelectorAll('#nodes tbody tr')].map((tr) => "
                      "[tr.getAttribute('data-node'), tr.querySelector('span.state').textContent]))") or {}
        return {n: got.get(n) for n in nodes} if nodes is not None else got

    def cell(self, node, cls):
        return self.js("(document.querySelector('tr[data-node=\"%s\"] td.%s') || {}).textContent" % (node, cls))

    def latest(self, node, column):
        return self.js("window.cscDashboard.plots.latest('%s', '%s')" % (node, column))

    def points(self, node, column):
        return self.js("window.cscDashboard.plots.points('%s', '%s')" % (node, column))

    def all_points(self, wanted):
        """{node: {column: points}} for `wanted` ({node: [columns]}), read in one call."""
        return self.driver.execute_script(
            "const p = window.cscDashboard.plots, w = arguments[0];"
            "return Object.fromEntries(Object.entries(w).map(([n, cs]) => [n, Object.fromEntries("
            "cs.map((c) => [c, p.points(n, c)]))]));", wanted)


def check_drawn_matches_recording(tc, drawn, csv_path, what):
    """What the page drew (`drawn`: {column: [[t, value], ...]}) equals the node's recording at
    the same trial times, to the recording's printed precision (at least 9 significant digits)."""
    cols, rows = read_csv(csv_path, list(drawn))
    times = [r[0] for r in rows]
    for c, points in drawn.items():
        tc.assertIsNotNone(points, "%s: the page has no line for %s" % (what, c))
        tc.assertGreater(len(points), 20, "%s: %s" % (what, c))
        k = cols.index(c)
        for tt, v in points:
            i = bisect.bisect_left(times, tt - 1e-7)
            tc.assertTrue(i < len(rows) and abs(times[i] - tt) < 1e-7,
                          "%s: the page drew %s at t = %r, a time the recording does not hold" % (what, c, tt))
            tc.assertAlmostEqual(v, rows[i][k], delta=1e-8 * max(1.0, abs(rows[i][k])),
                                 msg="%s: %s at t = %r" % (what, c, tt))
