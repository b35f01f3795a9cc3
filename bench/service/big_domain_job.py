#!/usr/bin/python3
"""Times jobs on a big open map through a real prserver (docs/performance.md,
"Big domains").

    /usr/bin/python3 bench/service/big_domain_job.py PRSERVER [SIDE [JOBS [PROTO_ROOT]]]

Starts PRSERVER (one worker) on a fresh database, creates a SIDE x SIDE open
domain (default 1000), submits JOBS jobs (default 3) with the paper's
defaults one after the other (the first learns from scratch, each later one
reuses every policy learned before it), and prints per job: SubmitTask's
latency, submit to end, and from the job's events the time from its claim to
its first trial, the trials themselves and from its last trial to its end;
then the server's peak resident memory (VmHWM). PROTO_ROOT (default this
repository's proto/) is compiled at run time, so the script also drives an
older prserver given that version's proto/. Job states are compared by
number, which the API keeps.
"""
import importlib
import os
import subprocess
import sys
import tempfile
import time

import grpc
from grpc_tools import protoc

server = sys.argv[1]
side = int(sys.argv[2]) if len(sys.argv) > 2 else 1000
jobs = int(sys.argv[3]) if len(sys.argv) > 3 else 3
proto_root = sys.argv[4] if len(sys.argv) > 4 else os.path.join(
    os.path.dirname(os.path.abspath(__file__)), "..", "..", "proto")

work = tempfile.mkdtemp(prefix="big-domain-")
well_known = os.path.join(os.path.dirname(protoc.__file__), "_proto")
if protoc.main(["protoc", "-I" + proto_root, "-I" + well_known, "--python_out=" + work,
                "--grpc_python_out=" + work, "policyreuse/v1/policy_reuse.proto"]) != 0:
    sys.exit("protoc failed")
sys.path.insert(0, work)
pb = importlib.import_module("policyreuse.v1.policy_reuse_pb2")
rpc = importlib.import_module("policyreuse.v1.policy_reuse_pb2_grpc")

port_file = os.path.join(work, "port")
proc = subprocess.Popen([server, "--db", os.path.join(work, "db"), "--listen", "127.0.0.1:0",
                         "--port_file", port_file, "--workers", "1", "--log_level", "warning"])
try:
    while not os.path.exists(port_file) or not open(port_file).read().strip():
        time.sleep(0.05)
    channel = grpc.insecure_channel("127.0.0.1:" + open(port_file).read().strip())
    stub = rpc.PolicyReuseStub(channel)
    wall = "#" * side
    rows = [wall] + ["#" + "." * (side - 2) + "#"] * (side - 2) + [wall]
    t0 = time.time()
    stub.CreateDomain(pb.CreateDomainRequest(
        domain_id="big", domain=pb.Domain(map_text="\n".join(rows) + "\n")))
    print(f"CreateDomain {time.time() - t0:.3f} s")

    def seconds(t):
        return t.seconds + t.nanos / 1e9

    for j in range(jobs):
        spec = pb.JobSpec(domain="domains/big",
                          task=pb.Task(goals=[pb.Cell(x=side // 2, y=side // 2 + j)]))
        spec.seed.value = 7
        t0 = time.time()
        job = stub.SubmitTask(pb.SubmitTaskRequest(spec=spec))
        t1 = time.time()
        while job.state < 3:  # QUEUED 1, RUNNING 2; 3, 4, 5 have ended.
            time.sleep(0.01)
            job = stub.GetJob(pb.GetJobRequest(name=job.name))
        t2 = time.time()
        events = list(stub.WatchJob(pb.WatchJobRequest(name=job.name)))
        trials = [e for e in events if e.WhichOneof("kind") == "trial"]
        claim = [e for e in events
                 if e.WhichOneof("kind") == "state_change" and e.state_change.state == 2][0]
        print(f"{job.name}: state {job.state}, {len(job.spec.candidate_policies)} candidates; "
              f"submit {t1 - t0:.3f} s, submit to end {t2 - t0:.3f} s; "
              f"claim to first trial {seconds(trials[0].time) - seconds(claim.time):.3f} s, "
              f"trials {seconds(trials[-1].time) - seconds(trials[0].time):.3f} s, "
              f"last trial to end {seconds(job.end_time) - seconds(trials[-1].time):.3f} s")
    with open(f"/proc/{proc.pid}/status") as status:
        hwm = [line for line in status if line.startswith("VmHWM")][0].split()[1]
    print(f"prserver VmHWM {int(hwm) / 1024:.0f} MiB")
finally:
    proc.terminate()
    proc.wait()
