#!/usr/bin/python3
"""Browser test of the live dashboard on a trial across two hosts: two network namespaces joined
by a veth pair (real UDP, unicast discovery, nothing else in them: no packet reaches the
machine's interfaces), config/ch6_nodelay.yaml with the operator and the master on host a (one
process) and the slave on host b, one `csc-launch --host` per namespace; only host a's launcher
serves the page, and headless Chromium in namespace a reads it.

The page must list host b's slave with its host, its state (engaged), its loop rate and trial
time from its status, and its monitoring rows drawn as host b's own recording holds them; when
host b's slave and launcher are SIGKILLed (the host is gone, no last word), the page shows the
master's safe state and the slave silent. Everything made here (namespaces, veth, processes, the
browser's profile) is removed at the end, even on failure; recordings and screenshots stay in
--out.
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

from browser_support import (Page, Trial, browser, check_drawn_matches_recording, console_errors, interfaces,
                             kill_netns_processes, require_browser, wait_for)

ARGS = None


class Hosts:
    """Namespaces NAMEa and NAMEb (10.78.N.1 / 10.78.N.2 on the veth ends NAMEa / NAMEb, lo up)."""

    def __init__(self):
        self.base = "cscbr%d" % (os.getpid() % 1000000)
        n = os.getpid() % 200 + 20
        self.ns = [self.base + "a", self.base + "b"]
        self.dev = list(self.ns)
        self.addr = ["10.78.%d.1" % n, "10.78.%d.2" % n]
        self.made = []

    def create(self):
        ip = "/bin/ip"
        for ns in self.ns:
            subprocess.run([ip, "netns", "add", ns], check=True)
            self.made.append(ns)
        steps = [[ip, "link", "add", self.dev[0], "type", "veth", "peer", "name", self.dev[1]]]
        for i in range(2):
            steps += [[ip, "link", "set", self.dev[i], "netns", self.ns[i]],
                      [ip, "-n", self.ns[i], "addr", "add", self.addr[i] + "/24", "dev", self.dev[i]],
                      [ip, "-n", self.ns[i], "link", "set", self.dev[i], "up"],
                      [ip, "-n", self.ns[i], "link", "set", "lo", "up"]]
        for s in steps:
            subprocess.run(s, check=True)

    def remove(self):
        """Kills what runs in the namespaces (only this test's processes can), then deletes them
        (the veth goes with them). A veth end left in the root namespace (set-up failed half way)
        is deleted too."""
        for ns in self.made:
            kill_netns_processes(ns)
            subprocess.run(["/bin/ip", "netns", "del", ns])
        if os.path.exists("/sys/class/net/" + self.dev[0]):
            subprocess.run(["/bin/ip", "link", "del", self.dev[0]])


def rx_packets(ns, dev):
    out = subprocess.run(["/bin/ip", "netns", "exec", ns, "cat", "/sys/class/net/%s/statistics/rx_packets" % dev],
                         capture_output=True, text=True, check=True).stdout
    return int(out)


def ns_interfaces(ns):
    out = subprocess.run(["/bin/ip", "netns", "exec", ns, "ls", "/sys/class/net"], capture_output=True, text=True,
                         check=True).stdout
    return sorted(out.split())


class MultiHostDashboard(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.profile = tempfile.mkdtemp(prefix="csc-chromium-")
        cls.driver = browser(cls.profile)

    @classmethod
    def tearDownClass(cls):
        cls.driver.quit()
        shutil.rmtree(cls.profile, ignore_errors=True)

    def test_other_hosts_slave_from_its_stream_and_its_loss_shows_safe(self):
        ns_a, ns_b = ARGS.ns
        addr_a, addr_b = ARGS.addr
        # Nothing but lo and the veth in either namespace: the trial cannot reach eth0.
        self.assertEqual(interfaces(), sorted(["lo", ns_a]))
        self.assertEqual(ns_interfaces(ns_b), sorted(["lo", ns_b]))
        sets = ["--set", "network.domain=%d" % (20 + os.getpid() % 60), "--set",
                "network.partition=browser-mh-%d" % os.getpid(), "--set", "runtime.ready_timeout_s=30", "--set",
                "runtime.processes=per_host"]
        for n in ("operator", "master"):
            sets += ["--set", "nodes.%s.host=a" % n, "--set", "nodes.%s.network.interfaces=[%s]" % (n, addr_a),
                     "--set", "nodes.%s.network.peers=[%s]" % (n, addr_b)]
        sets += ["--set", "nodes.slave.host=b", "--set", "nodes.slave.network.interfaces=[%s]" % addr_b,
                 "--set", "nodes.slave.network.peers=[%s]" % addr_a]
        trial_file = os.path.join(ARGS.config, "ch6_nodelay.yaml")
        out = os.path.join(ARGS.out, "multihost")
        rx_b0 = rx_packets(ns_b, ns_b)
        page = Page(self.driver, ARGS.out)
        b = Trial(ARGS.bin, trial_file, os.path.join(out, "b"), ["--host", "b"] + sets, dashboard=False,
                  prefix=["/bin/ip", "netns", "exec", ns_b], duration_s=60)
        try:
            a = Trial(ARGS.bin, trial_file, os.path.join(out, "a"), ["--host", "a"] + sets, duration_s=60)
            try:
                page.open(a.url, ["operator", "master", "slave"])
                # The slave's row: host b, its state, its loop rate and trial time (its status).
                self.assertEqual(page.cell("slave", "host"), "b")
                self.assertEqual(page.cell("master", "host"), "a")
                status = wait_for("the slave's status on the page", lambda: page.js("window.cscDashboard.status.slave"), 10)
                self.assertGreater(status["rate_hz"], 900, status)
                self.assertLess(status["rate_hz"], 1100, status)
                rate = float(page.cell("slave", "rate"))
                self.assertAlmostEqual(rate, 1000, delta=100)
                t0 = float(page.cell("slave", "time"))
                # ... and its monitoring rows, drawn and advancing.
                first = page.points("slave", "x_s1")[-1]
                time.sleep(1.0)
                second = page.points("slave", "x_s1")[-1]
                self.assertGreater(second[0], first[0] + 0.5, "the slave's drawn line did not advance in 1 s")
                self.assertGreater(float(page.cell("slave", "time")), t0, "the slave's trial time did not advance")
                drawn = page.all_points({"slave": ["x_s1", "s_s", "F_e", "u_s"], "master": ["x_m1", "s_m", "F_r", "u_m"]})
                self.assertEqual(console_errors(self.driver), [])
                page.shot("dashboard_multihost_engaged")
                self.assertGreater(rx_packets(ns_b, ns_b) - rx_b0, 1000, "the master's samples did not cross the veth")

                # Host b goes away at once: its slave and its launcher SIGKILLed (no last status).
                slave_pid = b.node_pid("csc-slave")
                os.kill(slave_pid, signal.SIGKILL)
                os.kill(b.launcher_pid(), signal.SIGKILL)
                wait_for("host b's slave to end", lambda: not os.path.exists("/proc/%d" % slave_pid), 10)
                wait_for("the master's safe state on the page", lambda: page.states(["master"])["master"] == "safe", 20)
                msg = wait_for("the master's message on the page", lambda: page.cell("master", "msg"), 10)
                self.assertIn("slave", msg)
                wait_for("the slave shown silent", lambda: page.states(["slave"]) == {"slave": "silent"}, 10)
                self.assertEqual(console_errors(self.driver), [])
                page.shot("dashboard_multihost_slave_host_killed")
                os.killpg(a.proc.pid, signal.SIGINT)
                a.wait(60)
            finally:
                a.close()
            check_drawn_matches_recording(self, drawn["master"], os.path.join(out, "a", "master.csv"), "master (host a)")
            check_drawn_matches_recording(self, drawn["slave"], os.path.join(out, "b", "slave.csv"), "slave (host b)")
            self.assertFalse(os.path.exists(os.path.join(out, "a", "slave.csv")), "host a ran the slave")
        finally:
            b.close()


def main():
    global ARGS
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", required=True)
    ap.add_argument("--config", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--ns", nargs=2, help=argparse.SUPPRESS)    # set by the outer run
    ap.add_argument("--addr", nargs=2, help=argparse.SUPPRESS)
    ARGS, rest = ap.parse_known_args()
    if ARGS.ns is None:
        # The outer run (root namespace): the two hosts, then this script again in host a.
        require_browser()
        signal.signal(signal.SIGTERM, lambda *_: sys.exit("terminated"))  # the finally below still runs
        hosts = Hosts()
        try:
            hosts.create()
            code = subprocess.call(["/bin/ip", "netns", "exec", hosts.ns[0], sys.executable, os.path.abspath(__file__),
                                    "--ns"] + hosts.ns + ["--addr"] + hosts.addr + sys.argv[1:])
        finally:
            hosts.remove()
        sys.exit(code)
    os.makedirs(ARGS.out, exist_ok=True)
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)


if __name__ == "__main__":
    main()
