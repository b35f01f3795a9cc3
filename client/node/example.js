#!/usr/bin/env node
// Submit a Policy Reuse task and watch it, from Node.js.
//
//   cd client/node && npm install && node example.js --server 127.0.0.1:50051
//
// Loads ../../proto at run time with @grpc/proto-loader (no code
// generation), submits a task on the office domain (goal 12,15 by default),
// prints a line every 100 trials and at phase changes, each candidate's
// similarity W_i and the result. A dropped stream is resumed with
// after_sequence. Then it exports the learned policy (a server stream) and
// imports it again as a copy (a client stream: metadata first, then the
// table's bytes in chunks). Exits 0 if the job ends JOB_STATE_SUCCEEDED, 2
// if it ends JOB_STATE_FAILED or JOB_STATE_CANCELLED, 10 + the gRPC status
// code if a call fails (as prclient does).
'use strict';

const path = require('node:path');
const { parseArgs } = require('node:util');
const grpc = require('@grpc/grpc-js');
const protoLoader = require('@grpc/proto-loader');

const PROTO_ROOT = path.join(__dirname, '..', '..', 'proto');

const { values: args } = parseArgs({
  options: {
    server: { type: 'string', default: process.env.PRSERVER_ADDRESS || '127.0.0.1:50051' },
    token: { type: 'string', default: process.env.PRSERVER_TOKEN || '' },
    domain: { type: 'string', default: 'office' },
    goal: { type: 'string', multiple: true, default: ['12,15'] },
    'total-trials': { type: 'string' },
    'from-scratch': { type: 'boolean', default: false },
  },
});

const definition = protoLoader.loadSync('policyreuse/v1/policy_reuse.proto', {
  includeDirs: [PROTO_ROOT],
  keepCase: true, // Field names as in the .proto: trials_done, not trialsDone.
  longs: String, // int64 sequence numbers and seeds exceed 2^53.
  enums: String,
  defaults: true,
  oneofs: true, // event.kind names the JobEvent field that is set.
});
const { PolicyReuse } = grpc.loadPackageDefinition(definition).policyreuse.v1;

const client = new PolicyReuse(args.server, grpc.credentials.createInsecure());
const metadata = new grpc.Metadata();
if (args.token) metadata.set('authorization', `Bearer ${args.token}`);

function call(method, request) {
  return new Promise((resolve, reject) => {
    const deadline = new Date(Date.now() + 30_000);
    client[method](request, metadata, { deadline }, (err, response) =>
      err ? reject(err) : resolve(response));
  });
}

// ExportPolicy: the table's binary bytes, from the stream's chunks.
function exportTable(name) {
  return new Promise((resolve, reject) => {
    const chunks = [];
    const stream = client.ExportPolicy({ name, format: 'EXPORT_FORMAT_BINARY' }, metadata);
    stream.on('data', (response) => chunks.push(response.data));
    stream.on('error', reject);
    stream.on('end', () => resolve(Buffer.concat(chunks)));
  });
}

// ImportPolicy: the metadata in the first message, then 64 KiB chunks of
// the table, so that a table of any size stays under the message limit.
function importTable(metadataMessage, data) {
  return new Promise((resolve, reject) => {
    const stream = client.ImportPolicy(metadata, (err, policy) =>
      err ? reject(err) : resolve(policy));
    stream.write(metadataMessage);
    for (let at = 0; at < data.length; at += 64 << 10) {
      stream.write({ data: data.subarray(at, at + (64 << 10)) });
    }
    stream.end();
  });
}

function cell(text) {
  const [x, y] = text.split(',').map(Number);
  return { x, y };
}

// Streams the job's events into onEvent until the job ends, calling again
// with the last sequence seen when the stream drops.
async function watch(name, onEvent) {
  let last = '0';
  for (let failures = 0; ;) {
    const error = await new Promise((resolve) => {
      const stream = client.WatchJob({ name, after_sequence: last }, metadata);
      stream.on('data', (event) => {
        last = event.sequence;
        failures = 0;
        onEvent(event);
      });
      stream.on('error', resolve);
      stream.on('end', () => resolve(null));
    });
    if (error === null) return;
    const retryable = [grpc.status.UNAVAILABLE, grpc.status.CANCELLED].includes(error.code);
    if (!retryable || failures >= 8) throw error;
    const delay = Math.min(8000, 500 * 2 ** failures++);
    console.error(`stream lost (${error.details}); resuming after event ${last} in ${delay} ms`);
    await new Promise((r) => setTimeout(r, delay));
  }
}

async function main() {
  const spec = {
    domain: `domains/${args.domain.replace(/^domains\//, '')}`,
    task: { goals: args.goal.map(cell) },
    from_scratch: args['from-scratch'],
  };
  // A wrapper message: leaving it out lets the server apply the default.
  if (args['total-trials'] !== undefined) spec.total_trials = { value: Number(args['total-trials']) };

  let job = await call('SubmitTask', { spec });
  console.log(`${job.name} submitted`);
  const total = job.progress.trials_total || (job.spec.total_trials || {}).value;
  let phase = null;
  await watch(job.name, (event) => {
    switch (event.kind) {
      case 'trial': {
        const t = event.trial;
        const changed = t.phase !== phase;
        phase = t.phase;
        if (changed || t.trial % 100 === 0 || t.trial === total) {
          console.log(`trial ${t.trial}/${total}  ${t.phase}  ${t.candidate_policy || '-'}  ` +
                      `gain ${t.gain.toFixed(4)}  avg ${t.average_gain.toFixed(4)}`);
        }
        break;
      }
      case 'candidate_scored': {
        const s = event.candidate_scored;
        console.log(`candidate ${s.policy}  W=${s.similarity.toFixed(4)}  (${s.trials} trials)`);
        break;
      }
      case 'selected':
        console.log(`selected ${event.selected.policy}`);
        break;
      case 'state_change':
        console.log(`${event.job}: ${event.state_change.state}`);
        break;
    }
  });

  job = await call('GetJob', { name: job.name });
  // job.error is a Status: a gRPC status code and a message.
  const error = job.error ? ` (${grpc.status[job.error.code]}: ${job.error.message})` : '';
  console.log(`state:          ${job.state}${error}`);
  if (job.state !== 'JOB_STATE_SUCCEEDED') return 2;
  const r = job.result;
  console.log(`chosen policy:  ${r.chosen_policy || '(from scratch)'}`);
  // W_i with its trials and 95 % interval.
  for (const c of r.candidates) {
    console.log(`  W(${c.policy}) = ${c.w.toFixed(4)} [${c.w_low.toFixed(4)}, ` +
                `${c.w_high.toFixed(4)}] over ${c.trials} trials${c.chosen ? ' (chosen)' : ''}`);
  }
  console.log(`learned policy: ${r.learned_policy || '(not stored)'}`);
  console.log(`average gain:   ${r.average_gain.toFixed(4)}`);
  console.log(`test gain:      ${r.test_gain.toFixed(4)} (${r.test_steps.toFixed(1)} steps)`);
  if (r.learned_policy) {
    const learned = await call('GetPolicy', { name: r.learned_policy });
    const table = await exportTable(r.learned_policy);
    const copy = await importTable(
      { policy: { domain: learned.domain, task: learned.task, display_name: 'copy' },
        format: 'EXPORT_FORMAT_BINARY' },
      table);
    const same = copy.checksum === learned.checksum ? 'checksum matches' : 'CHECKSUM DIFFERS';
    console.log(`re-imported:    ${copy.name} (${table.length} bytes, ${same})`);
    if (copy.checksum !== learned.checksum) return 1;
  }
  return 0;
}

main()
  .then((code) => {
    client.close();
    process.exitCode = code;
  })
  .catch((err) => {
    client.close();
    if (err.code === undefined) throw err;
    console.error(`example.js: ${grpc.status[err.code]}: ${err.details}`);
    process.exitCode = 10 + err.code;
  });
