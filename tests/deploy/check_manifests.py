#!/usr/bin/env python3
"""Checks deploy/'s Dockerfile, Compose file and Kubernetes manifests
against what they must say (tests/deploy/deploy_lint.sh runs it after
yamllint): the build steps are CI's scripts, every prserver flag they pass
exists, the probes are gRPC probes on the served port, the Secret keys
they read are the example Secret's, and so on. No container daemon or
cluster is needed: this reads the files.

usage: check_manifests.py REPO_ROOT PRSERVER_HELPFULL_FILE
"""
import pathlib
import re
import shlex
import sys

import yaml

failures = []


def check(condition, message):
    if not condition:
        failures.append(message)


def flags_of(args):
    """The --names of a list of prserver arguments."""
    return {a.split("=", 1)[0][2:] for a in args if a.startswith("--")}


def dockerfile_stages(text):
    """[(base image, [instructions])] with continuation lines joined."""
    stages = []
    for line in re.sub(r"\\\n", " ", text).splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        word, _, rest = line.partition(" ")
        if word.upper() == "FROM":
            stages.append((rest.split()[0], []))
        else:
            check(stages, "Dockerfile: an instruction before the first FROM")
            stages[-1][1].append((word.upper(), rest.strip()))
    return stages


def main():
    root = pathlib.Path(sys.argv[1])
    known_flags = set(re.findall(r"--([a-z_]+)", pathlib.Path(sys.argv[2]).read_text()))
    check("db" in known_flags and "listen" in known_flags,
          "prserver --helpfull does not list --db and --listen")

    # --- Dockerfile ---
    docker = root / "deploy/docker"
    stages = dockerfile_stages((docker / "Dockerfile").read_text())
    check(len(stages) == 2, f"Dockerfile: {len(stages)} stages, expected build and runtime")
    if len(stages) == 2:
        (build_base, build), (run_base, runtime) = stages
        check(build_base == "debian:bookworm", f"Dockerfile: build stage on {build_base}")
        check(run_base == "debian:bookworm", f"Dockerfile: runtime stage on {run_base}")
        runs = [rest for word, rest in build if word == "RUN"]
        ci = (root / "deploy/test.sh").read_text()
        # The build stage runs exactly the scripts CI runs, nothing else.
        for script in ("deploy/setup.sh", "deploy/build.sh"):
            check(any(f"bash {script}" in r for r in runs),
                  f"Dockerfile: the build stage does not run {script}")
            check(f"bash {script}" in ci, f"deploy/test.sh (CI) does not run {script}")
        for r in runs:
            check(re.fullmatch(r"(\w+=\S+ )*bash deploy/(setup|build)\.sh( [\w-]+)*", r),
                  f"Dockerfile: a build step that is not one of CI's scripts: RUN {r}")
        check("deploy/test.sh" in (root / ".ci/run").read_text(), ".ci/run does not run deploy/test.sh")
        words = [w for w, _ in runtime]
        users = [rest for w, rest in runtime if w == "USER"]
        check(users and users[-1] not in ("root", "0"), "Dockerfile: the runtime stage runs as root")
        check("VOLUME" in words, "Dockerfile: no VOLUME for the SQLite file")
        check(any(w == "EXPOSE" and "50051" in rest for w, rest in runtime),
              "Dockerfile: the gRPC port 50051 is not exposed")
        health = [rest for w, rest in runtime if w == "HEALTHCHECK"]
        check(health and '"prserver", "health"' in health[0],
              "Dockerfile: no HEALTHCHECK through `prserver health`")
        cmd = [rest for w, rest in runtime if w == "CMD"]
        if cmd:
            args = yaml.safe_load(cmd[-1])
            check(not flags_of(args) - known_flags,
                  f"Dockerfile: CMD passes unknown flags {flags_of(args) - known_flags}")
        check(any(w == "RUN" and "runtime-packages.txt" in rest for w, rest in runtime),
              "Dockerfile: the runtime packages do not come from runtime-packages.txt")

    # --- Compose ---
    compose = yaml.safe_load((docker / "compose.yaml").read_text())
    services = compose.get("services", {})
    check("postgres" in services, "compose.yaml: no postgres service")
    server = services.get("prserver", {})
    check(server.get("deploy", {}).get("replicas") == 3, "compose.yaml: prserver is not 3 replicas")
    dockerfile = server.get("build", {}).get("dockerfile", "")
    context = docker / server.get("build", {}).get("context", ".")
    check((context / dockerfile).resolve() == (docker / "Dockerfile").resolve(),
          f"compose.yaml: builds {dockerfile} in {context}, not deploy/docker/Dockerfile")
    command = " ".join(server.get("command", []))
    args = shlex.split(command.split("exec prserver", 1)[-1])
    check(not flags_of(args) - known_flags,
          f"compose.yaml: unknown prserver flags {flags_of(args) - known_flags}")
    check("--auth_token_file=/run/secrets/prserver_token" in args,
          "compose.yaml: the token does not come from the prserver_token secret")
    check("prserver_token" in server.get("secrets", []) and
          "prserver_token" in compose.get("secrets", {}),
          "compose.yaml: prserver_token is not a secret of prserver")
    dbs = [a for a in args if a.startswith("--db=")]
    check(dbs and re.fullmatch(r"--db=postgresql://[^:@/]+@[^/]+/\w+", dbs[0]),
          f"compose.yaml: --db is not a PostgreSQL URI without a password: {dbs}")
    for name, service in services.items():
        if name.startswith("prserver") and "command" in service and name != "prserver":
            extra = flags_of(service["command"]) - known_flags
            check(not extra, f"compose.yaml: {name} passes unknown flags {extra}")

    # --- Kubernetes ---
    k8s = root / "deploy/k8s"
    secret = yaml.safe_load((k8s / "secret.example.yaml").read_text())
    secret_keys = set(secret.get("stringData", {}))
    docs = []
    for path in sorted(k8s.rglob("*.yaml")):
        docs += [(path.relative_to(root), d) for d in yaml.safe_load_all(path.read_text()) if d]
    kinds = {}
    for path, doc in docs:
        kinds.setdefault(doc["kind"], []).append((path, doc))
    services_by_name = {d["metadata"]["name"]: d for _, d in kinds.get("Service", [])}
    workloads = kinds.get("Deployment", []) + kinds.get("StatefulSet", [])
    check(len(kinds.get("Deployment", [])) == 1 and len(kinds.get("StatefulSet", [])) == 1,
          "deploy/k8s: expected one Deployment and one StatefulSet")
    for path, doc in workloads:
        name = f"{path}: {doc['kind']} {doc['metadata']['name']}"
        spec = doc["spec"]
        pod = spec["template"]["spec"]
        want = 3 if doc["kind"] == "Deployment" else 1
        check(spec.get("replicas") == want, f"{name}: {spec.get('replicas')} replicas, not {want}")
        check(spec["selector"]["matchLabels"].items() <= spec["template"]["metadata"]["labels"].items(),
              f"{name}: the selector does not match the pod's labels")
        check(pod.get("securityContext", {}).get("runAsNonRoot") is True, f"{name}: may run as root")
        if doc["kind"] == "StatefulSet":
            check(spec.get("volumeClaimTemplates"), f"{name}: no volume for the SQLite file")
            check(spec.get("serviceName") in services_by_name,
                  f"{name}: serviceName {spec.get('serviceName')} is no Service")
        for c in pod["containers"]:
            extra = flags_of(c.get("args", [])) - known_flags
            check(not extra, f"{name}: unknown prserver flags {extra}")
            ports = {p["containerPort"] for p in c.get("ports", [])}
            for probe in ("livenessProbe", "readinessProbe"):
                grpc = c.get(probe, {}).get("grpc")
                check(grpc is not None, f"{name}: {probe} is not a gRPC probe")
                check(grpc is None or grpc.get("port") in ports,
                      f"{name}: {probe} probes a port the container does not serve")
            resources = c.get("resources", {})
            for part in ("requests", "limits"):
                check({"cpu", "memory"} <= set(resources.get(part, {})),
                      f"{name}: no cpu and memory {part}")
            check("--auth_token_file=/etc/prserver/token" in c.get("args", []),
                  f"{name}: the token is not read from the Secret's file")
            refs = [e["valueFrom"]["secretKeyRef"] for e in c.get("env", [])
                    if "secretKeyRef" in e.get("valueFrom", {})]
            for volume in pod.get("volumes", []):
                for item in volume.get("secret", {}).get("items", []):
                    refs.append({"name": volume["secret"]["secretName"], "key": item["key"]})
            for ref in refs:
                check(ref["name"] == secret["metadata"]["name"] and ref["key"] in secret_keys,
                      f"{name}: reads {ref}, which secret.example.yaml does not have")
            if doc["kind"] == "Deployment":
                check("--db=$(PRSERVER_DB)" in c.get("args", []) and
                      any(e["name"] == "PRSERVER_DB" for e in c.get("env", [])),
                      f"{name}: the PostgreSQL URI does not come from the Secret")
            else:
                mounts = {m["mountPath"] for m in c.get("volumeMounts", [])}
                dbs = [a[5:] for a in c.get("args", []) if a.startswith("--db=")]
                check(dbs and str(pathlib.PurePath(dbs[0]).parent) in mounts,
                      f"{name}: the SQLite file is not on the volume")
        selected = [s for s in services_by_name.values()
                    if s["spec"]["selector"].items() <= spec["template"]["metadata"]["labels"].items()]
        check(selected, f"{name}: no Service selects its pods")

    for f in failures:
        print(f"check_manifests: {f}", file=sys.stderr)
    print(f"check_manifests: {len(failures)} problems")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
