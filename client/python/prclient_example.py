#!/usr/bin/python3
"""Submit a Policy Reuse task and watch it, from Python.

Uses only Debian's python3-grpcio and python3-grpc-tools: the stubs are
generated from proto/ into a temporary directory at run time, so there is
nothing to build or install first.

    /usr/bin/python3 client/python/prclient_example.py --server 127.0.0.1:50051

Submits a task on the office domain (goal 12,15 by default), prints a line
every 100 trials and at phase changes, each candidate's similarity W_i, and
the result. A dropped stream is resumed with after_sequence, as the API
intends. Then it exports the learned policy (a server stream) and imports it
again as a copy (a client stream). Exits 0 if the job ends
JOB_STATE_SUCCEEDED (and the copy's checksum matches), 2 if it ends
JOB_STATE_FAILED or JOB_STATE_CANCELLED, and 10 + the gRPC status code if a
call fails (as prclient does).
"""

import argparse
import importlib
import os
import sys
import tempfile
import time

import grpc
import grpc_tools
from grpc_tools import protoc

PROTO_ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "proto")
PROTO_FILE = "policyreuse/v1/policy_reuse.proto"


def load_stubs(out_dir):
    """Compiles the API into out_dir and imports the generated modules."""
    well_known = os.path.join(os.path.dirname(grpc_tools.__file__), "_proto")
    args = [
        "grpc_tools.protoc",
        "-I" + PROTO_ROOT,
        "-I" + well_known,
        "--python_out=" + out_dir,
        "--grpc_python_out=" + out_dir,
        PROTO_FILE,
    ]
    if protoc.main(args) != 0:
        sys.exit("prclient_example: protoc failed on " + PROTO_FILE)
    sys.path.insert(0, out_dir)
    pb = importlib.import_module("policyreuse.v1.policy_reuse_pb2")
    rpc = importlib.import_module("policyreuse.v1.policy_reuse_pb2_grpc")
    return pb, rpc


def parse_cell(text, pb):
    x, y = (int(v) for v in text.split(","))
    return pb.Cell(x=x, y=y)


def watch(stub, pb, job_name, metadata, on_event, attempts=8):
    """Streams the job's events until it ends, resuming after drops."""
    last = 0
    failures = 0
    while True:
        try:
            request = pb.WatchJobRequest(name=job_name, after_sequence=last)
            for event in stub.WatchJob(request, metadata=metadata):
                last = event.sequence
                failures = 0
                on_event(event)
            return
        except grpc.RpcError as e:
            retryable = e.code() in (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.CANCELLED)
            if not retryable or failures >= attempts:
                raise
            delay = min(8.0, 0.5 * 2**failures)
            failures += 1
            print(f"stream lost ({e.code().name}); resuming after event {last} in {delay:.1f}s",
                  file=sys.stderr)
            time.sleep(delay)


def reimport(stub, pb, name, metadata):
    """Exports policy `name` (a server stream) and imports it again as a copy
    (a client stream: the metadata first, then the table in 64 KiB chunks,
    so a table of any size stays under the message limit)."""
    learned = stub.GetPolicy(pb.GetPolicyRequest(name=name), metadata=metadata, timeout=30)
    request = pb.ExportPolicyRequest(name=name, format=pb.EXPORT_FORMAT_BINARY)
    table = b"".join(r.data for r in stub.ExportPolicy(request, metadata=metadata, timeout=60))

    def messages():
        yield pb.ImportPolicyRequest(
            policy=pb.Policy(domain=learned.domain, task=learned.task, display_name="copy"),
            format=pb.EXPORT_FORMAT_BINARY)
        for at in range(0, len(table), 64 << 10):
            yield pb.ImportPolicyRequest(data=table[at:at + (64 << 10)])

    copy = stub.ImportPolicy(messages(), metadata=metadata, timeout=60)
    same = "checksum matches" if copy.checksum == learned.checksum else "CHECKSUM DIFFERS"
    print(f"re-imported:    {copy.name} ({len(table)} bytes, {same})")
    return copy.checksum == learned.checksum


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--server", default=os.environ.get("PRSERVER_ADDRESS", "127.0.0.1:50051"))
    parser.add_argument("--token", default=os.environ.get("PRSERVER_TOKEN", ""))
    parser.add_argument("--domain", default="office")
    parser.add_argument("--goal", action="append", help="x,y; repeatable (default 12,15)")
    parser.add_argument("--total-trials", type=int, help="K (server default 2000)")
    parser.add_argument("--from-scratch", action="store_true")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory(prefix="prclient-py-") as out_dir:
        pb, rpc = load_stubs(out_dir)
        metadata = [("authorization", "Bearer " + args.token)] if args.token else []
        with grpc.insecure_channel(args.server) as channel:
            stub = rpc.PolicyReuseStub(channel)
            spec = pb.JobSpec(
                domain="domains/" + args.domain.removeprefix("domains/"),
                task=pb.Task(goals=[parse_cell(g, pb) for g in (args.goal or ["12,15"])]),
                from_scratch=args.from_scratch,
            )
            if args.total_trials is not None:
                # A wrapper message: setting .value marks the field as given.
                spec.total_trials.value = args.total_trials
            try:
                job = stub.SubmitTask(pb.SubmitTaskRequest(spec=spec), metadata=metadata, timeout=30)
                print(f"{job.name} submitted")
                total = job.progress.trials_total or job.spec.total_trials.value
                phase = [None]

                def on_event(event):
                    kind = event.WhichOneof("kind")
                    if kind == "trial":
                        t = event.trial
                        changed = t.phase != phase[0]
                        phase[0] = t.phase
                        if changed or t.trial % 100 == 0 or t.trial == total:
                            print(f"trial {t.trial}/{total}  {pb.Phase.Name(t.phase)}  "
                                  f"{t.candidate_policy or '-'}  gain {t.gain:.4f}  "
                                  f"avg {t.average_gain:.4f}")
                    elif kind == "candidate_scored":
                        s = event.candidate_scored
                        print(f"candidate {s.policy}  W={s.similarity:.4f}  ({s.trials} trials)")
                    elif kind == "selected":
                        print(f"selected {event.selected.policy}")
                    elif kind == "state_change":
                        print(f"{event.job}: {pb.JobState.Name(event.state_change.state)}")

                watch(stub, pb, job.name, metadata, on_event)
                job = stub.GetJob(pb.GetJobRequest(name=job.name), metadata=metadata, timeout=30)
                r = job.result
                if job.state == pb.JOB_STATE_SUCCEEDED and r.learned_policy:
                    copied = reimport(stub, pb, r.learned_policy, metadata)
            except grpc.RpcError as e:
                print(f"prclient_example: {e.code().name}: {e.details()}", file=sys.stderr)
                return 10 + e.code().value[0]

            r = job.result
            error = ""
            if job.HasField("error"):  # A gRPC status code number and a message.
                names = {c.value[0]: c.name for c in grpc.StatusCode}
                code = names.get(job.error.code, str(job.error.code))
                error = f" ({code}: {job.error.message})"
            print(f"state:          {pb.JobState.Name(job.state)}{error}")
            if job.state == pb.JOB_STATE_SUCCEEDED:
                print(f"chosen policy:  {r.chosen_policy or '(from scratch)'}")
                for c in r.candidates:  # W_i with its trials and 95 % interval.
                    mark = " (chosen)" if c.chosen else ""
                    print(f"  W({c.policy}) = {c.w:.4f} [{c.w_low:.4f}, {c.w_high:.4f}]"
                          f" over {c.trials} trials{mark}")
                print(f"learned policy: {r.learned_policy or '(not stored)'}")
                print(f"average gain:   {r.average_gain:.4f}")
                print(f"test gain:      {r.test_gain:.4f} ({r.test_steps:.1f} steps)")
            if job.state != pb.JOB_STATE_SUCCEEDED:
                return 2
            return 0 if not r.learned_policy or copied else 1


if __name__ == "__main__":
    sys.exit(main())
