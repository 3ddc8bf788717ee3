#!/usr/bin/python3
"""Browser tests of the live dashboard and of report.html: headless Chromium (Debian's chromium,
chromium-driver and python3-selenium) against a running trial.

The whole test runs inside a network namespace of its own holding only `lo` (created here,
removed at the end even on failure): the trial's DDS traffic and anything Chromium might send
stay inside it. Screenshots of every page are kept in --out.
"""
import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

from browser_support import (Page, Trial as Launch, browser, check_drawn_matches_recording, console_errors,
                             in_private_netns, read_csv, require_browser, wait_for)

ARGS = None


def Trial(name, extra_sets=()):
    """The ch6_nodelay trial with its dashboard, recordings in --out/NAME."""
    sets = ["--set", "network.partition=browser-%d-%s" % (os.getpid(), name)]
    for s in extra_sets:
        sets += ["--set", s]
    return Launch(ARGS.bin, os.path.join(ARGS.config, "ch6_nodelay.yaml"), os.path.join(ARGS.out, name), sets)


class Dashboard(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.profile = tempfile.mkdtemp(prefix="csc-chromium-")
        cls.driver = browser(cls.profile)

    @classmethod
    def tearDownClass(cls):
        cls.driver.quit()
        shutil.rmtree(cls.profile, ignore_errors=True)

    def setUp(self):
        self.page = Page(self.driver, ARGS.out)

    def blank(self):
        self.page.blank()

    def shot(self, name):
        self.page.shot(name)

    def js(self, script):
        return self.page.js(script)

    def open_page(self, trial):
        self.page.open(trial.url, ["operator", "master", "slave"])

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
            check_drawn_matches_recording(self, drawn, os.path.join(t.out, "master.csv"), "master")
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
        sys.exit(in_private_netns(__file__, sys.argv[1:]))
    require_browser()
    os.makedirs(ARGS.out, exist_ok=True)
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)


if __name__ == "__main__":
    main()
