#!/usr/bin/env python3
"""Checks deploy/docker/runtime-packages.txt (tests/deploy/deploy_lint.sh
runs it): every package in it exists (apt-cache show), and every shared
library the given binaries load (readelf -d: NEEDED) comes from one of them
or from the base image's libc6, libstdc++6, libgcc-s1 (dpkg -S). A handful
of processes in all, so that it stays fast on a busy machine.

usage: check_runtime_packages.py RUNTIME_PACKAGES_TXT BINARY...
"""
import os
import re
import subprocess
import sys

BASE = {"libc6", "libstdc++6", "libgcc-s1"}


def run(args):
    return subprocess.run(args, capture_output=True, text=True, check=False).stdout


def main():
    with open(sys.argv[1]) as f:
        runtime = [line.strip() for line in f if line.strip() and not line.startswith("#")]
    failures = []
    known = set(re.findall(r"^Package: (\S+)$", run(["apt-cache", "show"] + runtime), re.M))
    failures += [f"runtime package {p} is not in apt-cache show" for p in runtime if p not in known]

    needs = []  # (binary, soname, the paths dpkg may know it by)
    for binary in sys.argv[2:]:
        if not os.access(binary, os.X_OK):
            failures.append(f"{binary} is not built")
            continue
        found = dict(re.findall(r"^\s*(\S+) => (\S+)", run(["ldd", binary]), re.M))
        for so in re.findall(r"\(NEEDED\)\s+Shared library: \[(\S+)\]", run(["readelf", "-d", binary])):
            if so not in found:
                failures.append(f"{os.path.basename(binary)} needs {so}, which is not found")
                continue
            # dpkg knows each file under one of the two names merged /usr
            # gives it, in the multiarch directory the loader found it in.
            multiarch = os.path.basename(os.path.dirname(found[so]))
            needs.append((os.path.basename(binary), so,
                          [f"/usr/lib/{multiarch}/{so}", f"/lib/{multiarch}/{so}"]))
    owners = {}
    for line in run(["dpkg", "-S"] + [p for _, _, paths in needs for p in paths]).splitlines():
        package, _, path = line.partition(": ")
        owners[path.strip()] = package.split(":")[0]
    for binary, so, paths in needs:
        package = next((owners[p] for p in paths if p in owners), None)
        if package is None:
            failures.append(f"no Debian package provides {so}, which {binary} needs")
        elif package not in runtime and package not in BASE:
            failures.append(f"{binary} needs {so} from {package}, which runtime-packages.txt lacks")
    for f in failures:
        print(f"check_runtime_packages: {f}", file=sys.stderr)
    print(f"check_runtime_packages: {len(needs)} libraries, {len(failures)} problems")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
