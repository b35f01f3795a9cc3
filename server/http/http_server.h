// The HTTP face of prserver (--http_listen): a JSON API over the same
// operations as gRPC (library.h, jobs.h: one source of truth), Server-Sent
// Events of a job's live events from the same store and job streams as
// WatchJob, and the dashboard's static files.
//
// Routes (every id as in the gRPC names; errors are JSON
// {"error":{"code":<http>,"status":"INVALID_ARGUMENT",..,"message":..}}
// whose message names the field or parameter at fault):
//   GET  /api/domains                 ListDomains  (?page_size=&page_token=)
//   GET  /api/domains/{id}            GetDomain
//   GET  /api/policies                ListPolicies (?domain=&page_size=&page_token=)
//   GET  /api/policies/{id}           GetPolicy    (?view=basic|full)
//   GET  /api/policies/{id}/map       the domain map, task and greedy action per cell
//   GET  /api/jobs                    ListJobs     (?state=queued|running|...&page_size=..)
//   POST /api/jobs                    SubmitTask   (body: SubmitTaskRequest as JSON)
//   GET  /api/jobs/{n}                GetJob
//   POST /api/jobs/{n}/cancel         CancelJob
//   GET  /api/jobs/{n}/curve          the learning curve in min/max buckets (?buckets=)
//   GET  /api/jobs/{n}/similarity     a similarity job's SimilarityMatrix (409 unless
//                                     it is one and has SUCCEEDED)
//   GET  /api/jobs/{n}/events         text/event-stream (event_stream.h)
//
// Auth: when the Authenticator has tokens, every /api request must carry
// "Authorization: Bearer <token>" or, for EventSource (which cannot set
// headers), "?access_token=<token>" (RFC 6750 section 2.3); prserver logs no
// URLs, so the token does not end up in a log. Static files are open (they
// hold no data).
//
// Threads: cpp-httplib serves each connection on a thread of a fixed pool
// of max_sse_connections + json_threads. An SSE connection holds its thread
// while it lives (httplib has no asynchronous responses), so at most
// max_sse_connections are open at once (503 beyond); an idle one sleeps on a
// waker of the job's stream and costs no CPU.
//
// Thread safety: Start and Shutdown from one thread; the handlers run on
// the pool.
#ifndef POLICY_REUSE_SERVER_HTTP_HTTP_SERVER_H_
#define POLICY_REUSE_SERVER_HTTP_HTTP_SERVER_H_

#include <atomic>
#include <memory>
#include <string>
#include <thread>

#include "absl/status/statusor.h"
#include "server/auth.h"
#include "server/job_stream.h"
#include "server/jobs.h"
#include "server/library.h"
#include "server/store.h"

namespace httplib {
class Server;
}

namespace policy_reuse::server::http {

struct HttpOptions {
  // Not owned; must outlive the server. Null or disabled: no auth.
  const Authenticator* auth = nullptr;
  int max_sse_connections = 32;
  int json_threads = 8;
  // Largest request body (a submitted task).
  size_t max_body_bytes = 1 << 20;
  // Directory of the dashboard's files; empty serves none.
  std::string static_dir;
  // Between SSE comments sent to an idle stream, which is how a dropped
  // connection is noticed.
  int sse_keepalive_ms = 15000;
};

class HttpServer {
 public:
  // None is owned; all must outlive the server.
  HttpServer(Store& store, Library& library, Jobs& jobs, StreamRegistry& streams,
             HttpOptions options);
  ~HttpServer();  // Shuts down if running.
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds "host:port" (port 0: the OS picks) and serves on a thread of its
  // own. Returns the port; UNAVAILABLE when it cannot bind,
  // INVALID_ARGUMENT for a malformed address.
  absl::StatusOr<int> Start(const std::string& listen);
  // Ends open event streams and stops serving; idempotent.
  void Shutdown();

  // For the handlers (http_server.cc, event_stream.cc).
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  std::unique_ptr<httplib::Server> server_;
  std::thread thread_;
};

}  // namespace policy_reuse::server::http

#endif  // POLICY_REUSE_SERVER_HTTP_HTTP_SERVER_H_
