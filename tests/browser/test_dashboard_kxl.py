#!/usr/bin/python3
"""Browser test of the live dashboard on a multilateral (k x l) trial: headless Chromium against
csc-launch running config/ch11_2x2.yaml over DDS (two operators, two masters, two slaves; one
process, as the README advises for many nodes on a 2-core machine: six processes there lose
peers while a browser draws).

The page must list every node with its state reaching engaged, draw values that advance for each
master and slave and equal each node's own CSV recording at the same trial times, give every
line of every panel a legend entry on the panel, every node a colour of its own (its lines in a
panel a dash pattern each), and log no console error. Runs in a network namespace of its own holding only lo (removed at the end even
on failure); the screenshot is kept in --out.
"""
import argparse
import os
import shutil
import signal
import sys
import tempfile
import time
import unittest

import yaml

from browser_support import (Page, Trial, browser, check_drawn_matches_recording, console_errors, in_private_netns,
                             require_browser)

ARGS = None
NODES = ["operator1", "operator2", "master1", "master2", "slave1", "slave2"]
# Signals compared with the recordings: positions, composites, forces and inputs of each role.
COMPARED = {"operator": ("x_op", "F_r"), "master": ("x_m1", "s_m", "F_r", "u_m"),
            "slave": ("x_s1", "s_s", "x_s1_ref", "F_e", "u_s")}


T0 = time.monotonic()


def step(what):
    print("%6.1f s  %s" % (time.monotonic() - T0, what), flush=True)


def role(node):
    return node.rstrip("0123456789")


class MultilateralDashboard(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.profile = tempfile.mkdtemp(prefix="csc-chromium-")
        cls.driver = browser(cls.profile, size="1600,2400")

    @classmethod
    def tearDownClass(cls):
        cls.driver.quit()
        shutil.rmtree(cls.profile, ignore_errors=True)

    def test_every_node_engaged_and_drawn_as_recorded(self):
        page = Page(self.driver, ARGS.out)
        t = Trial(ARGS.bin, os.path.join(ARGS.config, "ch11_2x2.yaml"), os.path.join(ARGS.out, "kxl"),
                  ["--set", "network.partition=browser-kxl-%d" % os.getpid(), "--set", "runtime.processes=per_host"],
                  duration_s=60)
        try:
            step("dashboard served")
            page.open(t.url, NODES, engaged=[])
            step("page open")
            # Every node has a row in the table, and its state reaches engaged.
            for n in NODES:
                self.assertEqual(page.cell(n, "name"), n)
            step("each engaged (at status trial time %s)" % page.wait_each_engaged(NODES, 30))
            self.assertEqual(len(t.children()), 1, "all six nodes in one process (runtime.processes=per_host)")
            # The drawn lines advance for every master and slave.
            pos = {n: ("x_m1" if role(n) == "master" else "x_s1") for n in NODES if role(n) in ("master", "slave")}
            newest = lambda n: (page.points(n, pos[n]) or [None])[-1]  # noqa: E731
            first = {n: newest(n) for n in pos}
            time.sleep(1.0)
            second = {n: newest(n) for n in pos}
            for n in pos:
                self.assertIsNotNone(first[n], n)
                self.assertGreater(second[n][0], first[n][0] + 0.5, "%s: the page's newest row did not advance in 1 s" % n)
            step("lines advance")
            drawn = page.all_points({n: list(COMPARED[role(n)]) for n in NODES})
            self.check_panels()
            self.assertEqual(console_errors(self.driver), [])
            page.shot("dashboard_kxl_engaged")
            step("checked and shot")
            os.killpg(t.proc.pid, signal.SIGINT)
            code = t.wait(60)
            # Stopped by the signal (6), not by a fault: every node says so in its summary.
            self.assertEqual(code, 6, "csc-launch:\n" + t.output())
            for n in NODES:
                with open(os.path.join(t.out, n + ".summary.yaml")) as f:
                    summary = yaml.safe_load(f)
                self.assertEqual((summary["exit_code"], summary["fault"]), (6, "none"), n)
            for n in NODES:
                check_drawn_matches_recording(self, drawn[n], os.path.join(t.out, n + ".csv"), n)
        finally:
            t.close()

    def check_panels(self):
        """Every panel: a line per (node, signal) it shows, each with a legend entry that is on
        the page inside its panel (none cut off or hidden), no two lines drawn alike, every node
        in one colour of its own in every panel, and a plot area that the legend does not
        squeeze; every master and slave has lines in the positions, composites, forces and
        inputs panels."""
        panels = self.driver.execute_script("""
            return window.cscDashboard.plots.charts.map((c) => {
              const box = c.canvas.closest('.panel').getBoundingClientRect();
              const items = [...c.legendElement.querySelectorAll('.legend-item')];
              return {title: c.panel, lines: c.data.datasets.map((d) => [d.node, d.column, d.borderColor,
                        (d.borderDash || []).join(',') + '/' + d.borderWidth]),
                      legend: items.map((e) => e.textContent),
                      outside: items.filter((e) => { const r = e.getBoundingClientRect();
                        return !(r.width > 0 && r.height > 0 && r.left >= box.left - 0.5 && r.right <= box.right + 0.5 &&
                                 r.top >= box.top - 0.5 && r.bottom <= box.bottom + 0.5); }).map((e) => e.textContent),
                      area: [c.chartArea.right - c.chartArea.left, c.chartArea.bottom - c.chartArea.top]};
            });""")
        self.assertGreaterEqual(len(panels), 6)
        by_title = {p["title"]: p for p in panels}
        colour_of = {}
        for p in panels:
            self.assertEqual(p["legend"], ["%s:%s" % (l[0], l[1]) for l in p["lines"]], "%s: a legend entry per line" % p["title"])
            self.assertEqual(p["outside"], [], "%s: legend entries cut off or hidden" % p["title"])
            styles = [(l[2], l[3]) for l in p["lines"]]
            self.assertEqual(len(set(styles)), len(styles), "%s: two lines look the same: %r" % (p["title"], p["lines"]))
            self.assertGreater(p["area"][0], 300, "%s: the plot area is %r px" % (p["title"], p["area"]))
            self.assertGreater(p["area"][1], 100, "%s: the plot area is %r px" % (p["title"], p["area"]))
            for l in p["lines"]:
                colour_of.setdefault(l[0], set()).add(l[2])
        self.assertEqual(sorted(colour_of), sorted(NODES), "every node has lines")
        for n, colours in colour_of.items():
            self.assertEqual(len(colours), 1, "%s is drawn in several colours: %r" % (n, colours))
        self.assertEqual(len({next(iter(c)) for c in colour_of.values()}), len(NODES), "two nodes share a colour")
        for prefix in ("positions", "composites", "forces", "control inputs"):
            title = next(t for t in by_title if t.startswith(prefix))
            nodes = {l[0] for l in by_title[title]["lines"]}
            for n in NODES:
                if role(n) in ("master", "slave"):
                    self.assertIn(n, nodes, "%s has no line of %s" % (title, n))
        return panels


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
