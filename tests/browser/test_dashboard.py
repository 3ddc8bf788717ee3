#!/usr/bin/python3
"""Browser tests of the live dashboard and of report.html: headless Chromium (Debian's chromium,
chromium-driver and python3-selenium) against a running trial.

The whole test runs inside a network namespace of its own holding only `lo` (created here,
removed at the end even on failure): the trial's DDS traffic and anything Chromium might send
stay inside it. Screenshots of every page are kept in --out.
"""
import argparse
import bisect
import csv
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

ARGS = None


def in_private_netns(argv):
    """Re-runs this script in a fresh network namespace holding only lo; returns its exit code."""
    ns = "csc-browser-%d" % os.getpid()
    subprocess.run(["ip", "netns", "add", ns], check=True)
    try:
        subprocess.run(["ip", "netns", "exec", ns, "ip", "link", "set", "lo", "up"], check=True)
        return subprocess.call(["ip", "netns", "exec", ns, sys.executable, os.path.abspath(__file__), "--in-netns"] + argv)
    finally:
        subprocess.run(["ip", "netns", "del", ns])


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    cols = rows[0]
    data = [[float(v) if v not in ("", "nan") else math.nan for v in r] for r in rows[1:] if len(r) == len(cols)]
    return cols, data


def browser(profile):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    o = webdriver.ChromeOptions()
    for a in ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1500,1400",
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
    """csc-launch with --dashboard on a free port, in its own process group (ended on exit)."""

    def __init__(self, name, extra_sets=()):
        self.out = os.path.join(ARGS.out, name)
        os.makedirs(self.out, exist_ok=True)
        cmd = [os.path.join(ARGS.bin, "csc-launch"), os.path.join(ARGS.config, "ch6_nodelay.yaml"), "--dashboard", "0",
               "--no-live", "--output=" + self.out, "--set", "trial.duration_s=90", "--set",
               "network.partition=browser-%d-%s" % (os.getpid(), name)]
        for s in extra_sets:
            cmd += ["--set", s]
        self.log = open(os.path.join(self.out, "launch.out"), "w+")
        self.proc = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)
        self.url = wait_for("the dashboard's address", self._url, 60)

    def _url(self):
        self.log.flush()
        with open(self.log.name) as f:
            m = re.search(r"dashboard at (http://127\.0\.0\.1:\d+/)", f.read())
        if self.proc.poll() is not None and not m:
            raise AssertionError("csc-launch exited with %s before serving" % self.proc.returncode)
        return m.group(1) if m else None

    def node_pid(self, exe):
        """PID of the launcher's child running `exe` (e.g. csc-slave)."""
        out = subprocess.run(["pgrep", "-P", str(self.proc.pid), "-x", exe], capture_output=True, text=True).stdout
        pids = [int(p) for p in out.split()]
        if len(pids) != 1:
            raise AssertionError("expected one %s child of csc-launch, found %r" % (exe, pids))
        return pids[0]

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


class Dashboard(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.profile = tempfile.mkdtemp(prefix="csc-chromium-")
        cls.driver = browser(cls.profile)

    @classmethod
    def tearDownClass(cls):
        cls.driver.quit()
        shutil.rmtree(cls.profile, ignore_errors=True)

    def blank(self):
        """Leaves the previous page; its console messages are read (and dropped) here."""
        self.driver.get("about:blank")
        self.driver.get_log("browser")

    def shot(self, name):
        self.driver.save_screenshot(os.path.join(ARGS.out, name + ".png"))

    def js(self, script):
        return self.driver.execute_script("return " + script)

    def open_page(self, trial):
        self.blank()
        self.driver.get(trial.url)
        wait_for("events on the page", lambda: self.js("window.cscDashboard && window.cscDashboard.events > 3"), 60)
        wait_for("every node engaged", lambda: all(
            s == "engaged" for s in self.js("Object.values(window.cscDashboard.states)") or ["-"]) and
            len(self.js("Object.keys(window.cscDashboard.states)")) == 3, 60)

    def test_live_values_follow_the_recording_and_a_lost_slave_shows_safe(self):
        t = Trial("live")
        try:
            self.open_page(t)
            first = self.js("window.cscDashboard.plots.latest('master', 'x_m1')")
            time.sleep(1.0)
            second = self.js("window.cscDashboard.plots.latest('master', 'x_m1')")
            self.assertGreater(second[0], first[0], "the page's newest master row did not advance in 1 s")
            drawn = {c: self.js("window.cscDashboard.plots.points('master', '%s')" % c) for c in ("x_m1", "F_m", "s_m")}
            self.assertEqual(console_errors(self.driver), [])
            self.shot("dashboard_engaged")
            os.kill(t.node_pid("csc-slave"), signal.SIGKILL)
            wait_for("the master's safe state on the page", lambda: self.js("window.cscDashboard.states.master") == "safe", 20)
            msg = wait_for("the master's message on the page", lambda: self.js(
                "document.querySelector('tr[data-node=master] td.msg').textContent"), 10)
            self.assertIn("slave", msg)
            self.shot("dashboard_slave_killed")
            os.killpg(t.proc.pid, signal.SIGINT)
            t.wait(60)
            # What the page drew equals the node's recording at the same trial times (to the
            # recording's printed precision: at least 9 significant digits).
            cols, rows = read_csv(os.path.join(t.out, "master.csv"))
            times = [r[0] for r in rows]
            for c, points in drawn.items():
                self.assertGreater(len(points), 20, c)
                k = cols.index(c)
                for tt, v in points:
                    i = bisect.bisect_left(times, tt - 1e-7)
                    self.assertTrue(i < len(rows) and abs(times[i] - tt) < 1e-7,
                                    "the page drew %s at t = %r, a time the recording does not hold" % (c, tt))
                    self.assertAlmostEqual(v, rows[i][k], delta=1e-8 * max(1.0, abs(rows[i][k])), msg="%s at t = %r" % (c, tt))
        finally:
            t.close()

    def test_estop_button_stops_every_node(self):
        t = Trial("estop")
        try:
            self.open_page(t)
            self.driver.find_element("id", "estop").click()
            alert = wait_for("the confirmation dialog", lambda: self._alert(), 10)
            self.assertIn("Emergency stop", alert.text)
            alert.accept()
            code = t.wait(30)
            self.assertNotEqual(code, 0, "csc-launch should report the emergency stop in its exit code")
            for node in ("operator", "master", "slave"):
                with open(os.path.join(t.out, node + ".summary.yaml")) as f:
                    text = f.read()
                self.assertIn("emergency stop", text, node)
                self.assertIn("dashboard", text, node)
            self.assertEqual(console_errors(self.driver), [])
        finally:
            t.close()

    def _alert(self):
        try:
            return self.driver.switch_to.alert
        except Exception:
            return None

    def test_report_opens_offline_and_holds_the_recording(self):
        out = os.path.join(ARGS.out, "report_sim")
        subprocess.run([os.path.join(ARGS.bin, "csc-sim"), os.path.join(ARGS.config, "ch6_delay.yaml"), "--no-plot",
                        "--duration", "5", "--output", out], check=True, stdout=subprocess.DEVNULL)
        self.blank()
        self.driver.get("file://" + os.path.join(out, "report.html"))
        wait_for("the report's script", lambda: self.js("window.cscReport !== undefined"), 30)
        self.assertEqual(console_errors(self.driver), [])
        self.shot("report")
        data = self.js("window.cscReport.data")
        self.assertTrue(data["design"]["gains"], "the design report has gains")
        self.assertIn(data["trial"]["fingerprint"], self.driver.page_source)
        with open(os.path.join(ARGS.config, "ch6_delay.yaml")) as f:
            self.assertEqual(data["trial"]["text"], f.read())
        for node in ("master", "slave", "operator"):
            cols, rows = read_csv(os.path.join(out, node + ".csv"))
            rec = data["recordings"][node]
            self.assertEqual(rec["columns"], cols)
            every = rec["every"]
            for c in ("x_m1", "x_s1", "F_e", "x_op"):
                if c not in cols:
                    continue
                pts = self.js("window.cscReport.plots.points('%s', '%s')" % (node, c))
                k = cols.index(c)
                expect = [(r[0], r[k]) for r in rows[::every]]
                if (len(rows) - 1) % every:
                    expect.append((rows[-1][0], rows[-1][k]))
                self.assertEqual(len(pts), len(expect), "%s:%s" % (node, c))
                for (t, v), (te, ve) in zip(pts, expect):
                    self.assertEqual(t, te)
                    self.assertAlmostEqual(v, ve, delta=1e-12 * max(1.0, abs(ve)))
        hist = self.js("window.cscReport.histograms.length")
        self.assertGreaterEqual(hist, 4, "one delay histogram per received stream")


def main():
    global ARGS
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", required=True)
    ap.add_argument("--config", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--in-netns", action="store_true")
    ARGS, rest = ap.parse_known_args()
    if not ARGS.in_netns:
        sys.exit(in_private_netns([a for a in sys.argv[1:]]))
    try:
        import selenium  # noqa: F401
    except ImportError:
        sys.exit("FAIL: python3-selenium is missing (scripts/setup installs it)")
    for exe in ("/usr/bin/chromedriver", "/usr/bin/chromium"):
        if not os.access(exe, os.X_OK):
            sys.exit("FAIL: %s is missing (scripts/setup installs chromium and chromium-driver)" % exe)
    os.makedirs(ARGS.out, exist_ok=True)
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)


if __name__ == "__main__":
    main()
