#!/usr/bin/env python3
"""The dashboard in a real browser: Debian's chromium driven by chromedriver
over WebDriver's HTTP protocol (the standard library only).

Starts prserver (--http_listen on an OS-picked loopback port) on a fresh
database, learns a small past policy, then submits a Policy Reuse job with
prclient and checks, in the browser, that the job's curve gains plotted
points while it runs, that it ends SUCCEEDED with its candidates' W_i, that
the learned policy's map draws one greedy arrow per free cell, that the
library, jobs and submit pages render at 1280x800 and 390x800, and that the
browser logged no console error, and opens a similarity job's heatmap from
its job page and checks its cells against the API. Saves screenshots to --out.

Usage: dashboard_test.py --build build --out out/dashboard
Prints 'browser: N passed, M failed' and exits non-zero on a failure.
"""
import argparse
import base64
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_file(path, proc, timeout=20):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if os.path.exists(path) and open(path).read().strip():
            return int(open(path).read())
        if proc.poll() is not None:
            raise RuntimeError(f"{proc.args[0]} exited with {proc.returncode}")
        time.sleep(0.05)
    raise RuntimeError(f"no {path} after {timeout} s")


def http(method, url, body=None, timeout=60):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, method=method,
                                 headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return json.loads(r.read() or b"{}")
    except urllib.error.HTTPError as e:
        raise RuntimeError(f"{method} {url}: {e.code} {e.read()[:500]!r}") from None


class Browser:
    def __init__(self, driver_url, width, height):
        self.base = driver_url
        caps = {"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:loggingPrefs": {"browser": "ALL"},
            "goog:chromeOptions": {
                "binary": shutil.which("chromium") or "/usr/bin/chromium",
                "args": ["--headless=new", "--no-sandbox", "--disable-gpu",
                         "--disable-dev-shm-usage", f"--window-size={width},{height}",
                         "--no-first-run", "--disable-extensions"]}}}}
        self.session = http("POST", f"{self.base}/session", caps)["value"]["sessionId"]
        self.url = f"{self.base}/session/{self.session}"

    def cmd(self, method, path, body=None):
        return http(method, self.url + path, body)["value"]

    def go(self, url):
        self.cmd("POST", "/url", {"url": url})

    def js(self, script, *args):
        return self.cmd("POST", "/execute/sync", {"script": script, "args": list(args)})

    def wait(self, script, timeout=30, what=""):
        deadline = time.time() + timeout
        while time.time() < deadline:
            value = self.js(script)
            if value:
                return value
            time.sleep(0.1)
        raise AssertionError(f"timed out waiting for {what or script}")

    def screenshot(self, path):
        with open(path, "wb") as f:
            f.write(base64.b64decode(self.cmd("GET", "/screenshot")))

    def resize(self, width, height):
        self.cmd("POST", "/window/rect", {"width": width, "height": height})

    def console_errors(self):
        for path in ("/se/log", "/log"):
            try:
                entries = self.cmd("POST", path, {"type": "browser"})
                return [e for e in entries if e.get("level") == "SEVERE"]
            except RuntimeError:
                continue
        raise RuntimeError("chromedriver returned no browser log")

    def quit(self):
        try:
            http("DELETE", self.url)
        except Exception:  # noqa: BLE001 - best effort at teardown
            pass


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--build", default="build")
    parser.add_argument("--out", default="out/dashboard")
    parser.add_argument("--trials", type=int, default=300000)
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    prserver = os.path.join(args.build, "server", "prserver")
    prclient = os.path.join(args.build, "client", "prclient")
    work = tempfile.mkdtemp(prefix="dashboard-test-")
    procs = []
    results = []

    def check(name, fn):
        t = time.time()
        try:
            fn()
            shown = browser.js("return document.querySelector('#status').textContent") if browser else ""
            assert not shown, f"the page shows an error: {shown}"
            results.append((name, None))
            print(f"browser: ok   {name} ({time.time() - t:.1f} s)", flush=True)
        except Exception as e:  # noqa: BLE001 - reported as a failure
            results.append((name, e))
            print(f"browser: FAIL {name}: {e}", flush=True)

    browser = None
    try:
        server = subprocess.Popen(
            [prserver, "--listen=127.0.0.1:0", f"--port_file={work}/port", f"--db={work}/db",
             "--http_listen=127.0.0.1:0", f"--http_port_file={work}/http.port", "--log_level=warning"],
            stdout=open(f"{work}/prserver.log", "w"), stderr=subprocess.STDOUT)
        procs.append(server)
        grpc_port = wait_file(f"{work}/port", server)
        http_port = wait_file(f"{work}/http.port", server)
        site = f"http://127.0.0.1:{http_port}"
        driver_port = free_port()
        driver = subprocess.Popen(
            [shutil.which("chromedriver") or "/usr/bin/chromedriver", f"--port={driver_port}"],
            stdout=open(f"{work}/chromedriver.log", "w"), stderr=subprocess.STDOUT)
        procs.append(driver)
        driver_url = f"http://127.0.0.1:{driver_port}"
        deadline = time.time() + 20
        while True:
            try:
                if http("GET", f"{driver_url}/status", timeout=2)["value"]["ready"]:
                    break
            except Exception:  # noqa: BLE001 - not up yet
                if time.time() > deadline:
                    raise
            time.sleep(0.1)
        browser = Browser(driver_url, 1280, 800)
        client = [prclient, f"--server=127.0.0.1:{grpc_port}"]
        # A past policy, so the job below has a candidate to score.
        subprocess.run(client + ["submit-task", "--domain", "office", "--goal", "3,3",
                                 "--from-scratch", "--total-trials", "3000", "--seed", "1",
                                 "--policy-id", "past-a", "--follow"],
                       check=True, stdout=subprocess.DEVNULL)

        def jobs_page():
            browser.go(site + "/#/jobs")
            browser.wait("return document.querySelectorAll('#jobs tbody tr[data-job]').length >= 1",
                         what="the jobs table")
            browser.screenshot(f"{args.out}/jobs-empty.png")

        check("jobs page lists the past job", jobs_page)

        job = json.loads(subprocess.run(
            client + ["--output", "json", "submit-task", "--domain", "office", "--goal", "12,15",
                      "--total-trials", str(args.trials), "--selection-trials", "2000",
                      "--seed", "7"], check=True, capture_output=True, text=True).stdout)
        job_id = job["name"].split("/")[1]

        def curve_grows():
            browser.go(f"{site}/#/jobs/{job_id}")
            first = int(browser.wait(
                "const n = +document.querySelector('#chart')?.dataset.points; return n > 0 && n",
                what="a first plotted point"))
            grown = int(browser.wait(
                f"const n = +document.querySelector('#chart').dataset.points; return n > {first} && n",
                timeout=30, what=f"more than {first} plotted points"))
            browser.screenshot(f"{args.out}/job-running.png")
            print(f"browser: plotted points {first} -> {grown}", flush=True)

        check("the job's curve grows while it runs", curve_grows)

        def job_ends():
            browser.wait("return document.querySelector('#job-state')?.textContent === 'succeeded'",
                         timeout=120, what="the job to succeed")
            browser.wait("return document.querySelectorAll('#scores tbody tr td.num').length >= 2",
                         what="the candidates' W_i")
            browser.wait("return +document.querySelector('#chart').dataset.points >= 1000",
                         what="the full, downsampled curve")
            time.sleep(0.6)  # The last redraw.
            browser.screenshot(f"{args.out}/job.png")

        check("the job ends with its W_i and its curve", job_ends)

        def policy_map():
            browser.wait("return document.querySelector('#learned')", what="the learned policy link")
            browser.js("document.querySelector('#learned').click()")
            arrows = int(browser.wait(
                "const c = document.querySelector('canvas#map'); return c && +c.dataset.arrows",
                what="the policy map's arrows"))
            domain = http("GET", f"{site}/api/domains/office")
            walls = domain["mapText"].count("#")
            goals = 1
            assert arrows == domain["width"] * domain["height"] - walls - goals, arrows
            browser.screenshot(f"{args.out}/policy.png")

        check("the learned policy's map draws an arrow per free cell", policy_map)

        def library_and_submit():
            browser.go(site + "/#/library")
            browser.wait("return document.querySelectorAll('table.policies tbody tr a').length >= 2",
                         what="two policies in the library")
            browser.screenshot(f"{args.out}/library.png")
            browser.go(site + "/#/submit")
            browser.wait("return document.querySelector('canvas#goal-map')?.width > 0",
                         what="the submit form's map")
            # Click a free cell (x=12, y=15) on the map, then submit.
            browser.js("""
              const c = document.querySelector('canvas#goal-map');
              const r = c.getBoundingClientRect(), cell = c.width / 24;
              const ev = new MouseEvent('click', {clientX: r.left + (12.5 * cell) * r.width / c.width,
                                                  clientY: r.top + (15.5 * cell) * r.height / c.height});
              c.dispatchEvent(ev);
              document.querySelector('#trials').value = 500;
              document.querySelector('#submit-button').click();""")
            browser.wait("return /#\\/jobs\\/\\d+/.test(location.hash)", what="the submitted job's page")
            submitted = http("GET", f"{site}/api/jobs/{browser.js('return location.hash.split(`/`)[2]')}")
            assert submitted["spec"]["task"]["goals"] == [{"x": 12, "y": 15}], submitted["spec"]

        check("library lists policies; submit form submits clicked goals", library_and_submit)

        def narrow():
            browser.resize(390, 800)
            browser.go(site + "/#/jobs")
            browser.wait("return document.querySelectorAll('#jobs tbody tr[data-job]').length >= 3",
                         what="three jobs")
            overflow = browser.js("return document.documentElement.scrollWidth - window.innerWidth")
            assert overflow <= 0, f"the page is {overflow} px wider than the window"
            browser.screenshot(f"{args.out}/jobs-narrow.png")
            browser.resize(1280, 800)

        check("the jobs page fits a narrow screen", narrow)

        def similarity_heatmap():
            sim = json.loads(subprocess.run(
                client + ["--output", "json", "similarity", "submit", "--domain", "office",
                          "--policy", "past-a", "--policy", f"job-{job_id}", "--trials", "50",
                          "--runs", "3", "--seed", "2"],
                check=True, capture_output=True, text=True).stdout)
            sim_id = sim["name"].split("/")[1]
            browser.go(f"{site}/#/jobs/{sim_id}")
            browser.wait("return document.querySelector('#similarity-link')",
                         what="the job page's link to its heatmap")
            browser.js("document.querySelector('#similarity-link').click()")
            browser.wait("return +document.querySelector('#heatmap')?.dataset.cells === 4",
                         timeout=60, what="the heatmap's 4 cells")
            browser.wait("return document.querySelector('#job-state')?.textContent === 'succeeded'",
                         timeout=60, what="the similarity job to succeed")
            matrix = http("GET", f"{site}/api/jobs/{sim_id}/similarity")
            cells = browser.js("""return [...document.querySelectorAll('#heatmap td.cell')].map(
                (td) => [+td.dataset.row, +td.dataset.col, +td.dataset.mean, td.textContent])""")
            assert len(cells) == 4, cells
            for row, col, mean, text in cells:
                want = matrix["mean"][row * 2 + col]
                assert abs(mean - want) < 1e-12, (row, col, mean, want)
                assert f"{want:.3f}" in text, (text, want)
            # Each column's largest entry is outlined.
            best = browser.js("return document.querySelectorAll('#heatmap td.cell.best').length")
            assert best == 2, best
            browser.screenshot(f"{args.out}/similarity.png")
            browser.resize(390, 800)
            browser.go(f"{site}/#/similarity/{sim_id}")
            browser.wait("return +document.querySelector('#heatmap')?.dataset.cells === 4",
                         what="the heatmap on a narrow screen")
            overflow = browser.js("return document.documentElement.scrollWidth - window.innerWidth")
            assert overflow <= 0, f"the page is {overflow} px wider than the window"
            browser.js("document.querySelector('#heatmap').scrollIntoView()")
            browser.screenshot(f"{args.out}/similarity-narrow.png")
            browser.resize(1280, 800)

        check("the similarity heatmap shows the matrix's cells", similarity_heatmap)

        def no_console_errors():
            errors = browser.console_errors()
            assert not errors, errors

        check("no console errors", no_console_errors)
    except Exception as e:  # noqa: BLE001 - setup failed
        results.append(("setup", e))
        print(f"browser: FAIL setup: {e}", flush=True)
    finally:
        if browser:
            browser.quit()
        for p in reversed(procs):
            p.terminate()
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
    failed = [n for n, e in results if e is not None]
    if failed:
        for name in ("prserver.log", "chromedriver.log"):
            path = os.path.join(work, name)
            if os.path.exists(path):
                print(f"--- {name} (tail)\n" + open(path).read()[-2000:])
    else:
        shutil.rmtree(work, ignore_errors=True)
    print(f"browser: {len(results) - len(failed)} passed, {len(failed)} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
