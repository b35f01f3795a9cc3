#include "server/http/http_server.h"

#include <charconv>
#include <filesystem>
#include <functional>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "google/protobuf/util/json_util.h"
#include "httplib.h"
#include "nlohmann/json.hpp"
#include "server/http/curve.h"
#include "server/http/event_stream.h"
#include "server/log.h"
#include "server/names.h"

namespace policy_reuse::server::http {

namespace pb = policyreuse::v1;

struct HttpServer::Impl {
  Store& store;
  Library& library;
  Jobs& jobs;
  StreamRegistry& streams;
  const HttpOptions options;
  std::atomic<bool> stopping{false};
  std::atomic<int> open_sse{0};
};

namespace {

constexpr int kMaxParamBytes = 1024;
constexpr int kCurveEventsPerRead = 10000;

int HttpStatusOf(absl::StatusCode code) {
  switch (code) {
    case absl::StatusCode::kOk:
      return 200;
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kOutOfRange:
      return 400;
    case absl::StatusCode::kUnauthenticated:
      return 401;
    case absl::StatusCode::kPermissionDenied:
      return 403;
    case absl::StatusCode::kNotFound:
      return 404;
    case absl::StatusCode::kAlreadyExists:
    case absl::StatusCode::kAborted:
    case absl::StatusCode::kFailedPrecondition:
      return 409;
    case absl::StatusCode::kResourceExhausted:
      return 429;
    case absl::StatusCode::kUnimplemented:
      return 501;
    case absl::StatusCode::kUnavailable:
      return 503;
    case absl::StatusCode::kDeadlineExceeded:
      return 504;
    default:
      return 500;
  }
}

void SendError(httplib::Response& res, const absl::Status& status) {
  const int http = HttpStatusOf(status.code());
  nlohmann::json body = {{"error",
                          {{"code", http},
                           {"status", absl::StatusCodeToString(status.code())},
                           {"message", std::string(status.message())}}}};
  res.status = http;
  res.set_content(body.dump(), "application/json");
}

void SendJson(httplib::Response& res, const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.always_print_primitive_fields = true;
  std::string json;
  if (auto s = google::protobuf::util::MessageToJsonString(message, &json, options); !s.ok()) {
    SendError(res, absl::InternalError("cannot print the response as JSON"));
    return;
  }
  res.set_content(json, "application/json");
}

template <typename T>
void Reply(httplib::Response& res, const absl::StatusOr<T>& result) {
  if (!result.ok()) return SendError(res, result.status());
  SendJson(res, *result);
}

// The query parameter `key`, or "" when absent; INVALID_ARGUMENT naming it
// when longer than kMaxParamBytes.
absl::StatusOr<std::string> Param(const httplib::Request& req, const std::string& key) {
  if (!req.has_param(key)) return std::string();
  std::string value = req.get_param_value(key);
  if (value.size() > kMaxParamBytes) {
    return absl::InvalidArgumentError(
        absl::StrCat("query parameter '", key, "' is longer than ", kMaxParamBytes, " bytes"));
  }
  return value;
}

// An integer parameter in [lo, hi]; `fallback` when absent.
absl::StatusOr<int64_t> IntParam(const httplib::Request& req, const std::string& key,
                                 int64_t fallback, int64_t lo, int64_t hi) {
  auto text = Param(req, key);
  if (!text.ok()) return text.status();
  if (text->empty()) return fallback;
  int64_t value = 0;
  if (!absl::SimpleAtoi(*text, &value) || value < lo || value > hi) {
    return absl::InvalidArgumentError(absl::StrCat("query parameter '", key,
                                                   "' must be an integer from ", lo, " to ", hi,
                                                   ", not '", text->substr(0, 40), "'"));
  }
  return value;
}

absl::StatusOr<pb::JobState> StateParam(const httplib::Request& req) {
  auto text = Param(req, "state");
  if (!text.ok()) return text.status();
  if (text->empty()) return pb::JOB_STATE_UNSPECIFIED;
  std::string upper = absl::AsciiStrToUpper(*text);
  if (!absl::StartsWith(upper, "JOB_STATE_")) upper = "JOB_STATE_" + upper;
  pb::JobState state;
  if (!pb::JobState_Parse(upper, &state) || state == pb::JOB_STATE_UNSPECIFIED) {
    return absl::InvalidArgumentError(
        absl::StrCat("query parameter 'state' must be queued, running, succeeded, failed or "
                     "cancelled, not '",
                     text->substr(0, 40), "'"));
  }
  return state;
}

// The job id of a path match, as "jobs/{n}".
std::string JobPathName(const httplib::Request& req) { return "jobs/" + req.matches[1].str(); }

bool Authorized(const HttpServer::Impl& impl, const httplib::Request& req) {
  const Authenticator* auth = impl.options.auth;
  if (auth == nullptr || !auth->enabled()) return true;
  if (req.has_header("Authorization")) {
    return auth->AllowsAuthorization(req.get_header_value("Authorization"));
  }
  if (req.has_param("access_token")) return auth->Allows(req.get_param_value("access_token"));
  return false;
}

// Folds the job's stored events into a curve of `buckets` buckets.
absl::StatusOr<Curve> ReadCurve(Store& store, int64_t job_id, int buckets) {
  CurveBuilder builder(buckets);
  int64_t after = 0;
  for (;;) {
    auto events = store.ReadEvents(job_id, after, kCurveEventsPerRead);
    if (!events.ok()) return events.status();
    if (events->empty()) break;
    for (const pb::JobEvent& e : *events) builder.Add(e);
    after = events->back().sequence();
  }
  return builder.curve();
}

void AddApiRoutes(httplib::Server& server, HttpServer::Impl& impl) {
  server.Get("/api/domains", [&](const httplib::Request& req, httplib::Response& res) {
    pb::ListDomainsRequest request;
    auto size = IntParam(req, "page_size", 0, 0, 1000);
    auto token = Param(req, "page_token");
    if (!size.ok()) return SendError(res, size.status());
    if (!token.ok()) return SendError(res, token.status());
    request.set_page_size(static_cast<int>(*size));
    request.set_page_token(*token);
    Reply(res, impl.library.ListDomains(request));
  });
  server.Get(R"(/api/domains/([^/]{1,100}))",
             [&](const httplib::Request& req, httplib::Response& res) {
               pb::GetDomainRequest request;
               request.set_name(DomainName(req.matches[1].str()));
               Reply(res, impl.library.GetDomain(request));
             });
  server.Get("/api/policies", [&](const httplib::Request& req, httplib::Response& res) {
    pb::ListPoliciesRequest request;
    auto size = IntParam(req, "page_size", 0, 0, 1000);
    auto token = Param(req, "page_token");
    auto domain = Param(req, "domain");
    if (!size.ok()) return SendError(res, size.status());
    if (!token.ok()) return SendError(res, token.status());
    if (!domain.ok()) return SendError(res, domain.status());
    request.set_page_size(static_cast<int>(*size));
    request.set_page_token(*token);
    if (!domain->empty()) {
      request.set_domain(absl::StartsWith(*domain, "domains/") ? *domain : DomainName(*domain));
    }
    Reply(res, impl.library.ListPolicies(request));
  });
  server.Get(
      R"(/api/policies/([^/]{1,100}))", [&](const httplib::Request& req, httplib::Response& res) {
        pb::GetPolicyRequest request;
        request.set_name(PolicyName(req.matches[1].str()));
        auto view = Param(req, "view");
        if (!view.ok()) return SendError(res, view.status());
        if (*view == "full") {
          request.set_view(pb::POLICY_VIEW_FULL);
        } else if (!view->empty() && *view != "basic") {
          return SendError(
              res, absl::InvalidArgumentError("query parameter 'view' must be basic or full"));
        }
        Reply(res, impl.library.GetPolicy(request));
      });
  server.Get(R"(/api/policies/([^/]{1,100})/map)",
             [&](const httplib::Request& req, httplib::Response& res) {
               pb::GetPolicyRequest request;
               request.set_name(PolicyName(req.matches[1].str()));
               request.set_view(pb::POLICY_VIEW_FULL);
               auto policy = impl.library.GetPolicy(request);
               if (!policy.ok()) return SendError(res, policy.status());
               pb::GetDomainRequest domain_request;
               domain_request.set_name(policy->domain());
               auto domain = impl.library.GetDomain(domain_request);
               if (!domain.ok()) return SendError(res, domain.status());
               nlohmann::json goals = nlohmann::json::array();
               for (const pb::Cell& c : policy->task().goals()) goals.push_back({c.x(), c.y()});
               nlohmann::json body = {{"policy", policy->name()},
                                      {"domain", domain->name()},
                                      {"width", domain->width()},
                                      {"height", domain->height()},
                                      {"mapText", domain->map_text()},
                                      {"goals", std::move(goals)},
                                      {"measuredGain", policy->measured_gain()},
                                      {"greedyActions", policy->greedy_actions()}};
               res.set_content(body.dump(), "application/json");
             });

  server.Get("/api/jobs", [&](const httplib::Request& req, httplib::Response& res) {
    pb::ListJobsRequest request;
    auto size = IntParam(req, "page_size", 0, 0, 1000);
    auto token = Param(req, "page_token");
    auto state = StateParam(req);
    if (!size.ok()) return SendError(res, size.status());
    if (!token.ok()) return SendError(res, token.status());
    if (!state.ok()) return SendError(res, state.status());
    request.set_page_size(static_cast<int>(*size));
    request.set_page_token(*token);
    request.set_state(*state);
    Reply(res, impl.jobs.ListJobs(request));
  });
  server.Post("/api/jobs", [&](const httplib::Request& req, httplib::Response& res) {
    pb::SubmitTaskRequest request;
    if (req.body.empty()) {
      return SendError(res,
                       absl::InvalidArgumentError(
                           "the body must be a SubmitTaskRequest as JSON, e.g. "
                           "{\"spec\":{\"domain\":\"domains/office\",\"task\":{\"goals\":[{\"x\":"
                           "12,\"y\":15}]}}}"));
    }
    if (auto s = google::protobuf::util::JsonStringToMessage(req.body, &request); !s.ok()) {
      return SendError(
          res, absl::InvalidArgumentError(absl::StrCat("body: not a SubmitTaskRequest: ",
                                                       std::string(s.message()).substr(0, 300))));
    }
    auto job = impl.jobs.SubmitTask(request);
    if (job.ok()) res.status = 201;
    Reply(res, job);
  });
  server.Get(R"(/api/jobs/([^/]{1,40}))", [&](const httplib::Request& req, httplib::Response& res) {
    pb::GetJobRequest request;
    request.set_name(JobPathName(req));
    Reply(res, impl.jobs.GetJob(request));
  });
  server.Get(R"(/api/jobs/([^/]{1,40})/similarity)",
             [&](const httplib::Request& req, httplib::Response& res) {
               pb::GetJobRequest request;
               request.set_name(JobPathName(req));
               Reply(res, impl.jobs.GetSimilarityMatrix(request));
             });
  server.Post(R"(/api/jobs/([^/]{1,40})/cancel)",
              [&](const httplib::Request& req, httplib::Response& res) {
                pb::CancelJobRequest request;
                request.set_name(JobPathName(req));
                Reply(res, impl.jobs.CancelJob(request));
              });
  server.Get(R"(/api/jobs/([^/]{1,40})/curve)",
             [&](const httplib::Request& req, httplib::Response& res) {
               auto id = ParseJobName("path", JobPathName(req));
               if (!id.ok()) return SendError(res, id.status());
               auto buckets = IntParam(req, "buckets", 1000, 1, kMaxCurveBuckets);
               if (!buckets.ok()) return SendError(res, buckets.status());
               pb::GetJobRequest request;
               request.set_name(JobPathName(req));
               if (auto job = impl.jobs.GetJob(request); !job.ok()) {
                 return SendError(res, job.status());
               }
               auto curve = ReadCurve(impl.store, *id, static_cast<int>(*buckets));
               if (!curve.ok()) return SendError(res, curve.status());
               res.set_content(CurveToJson(*curve), "application/json");
             });
  server.Get(R"(/api/jobs/([^/]{1,40})/events)", [&](const httplib::Request& req,
                                                     httplib::Response& res) {
    pb::GetJobRequest request;
    request.set_name(JobPathName(req));
    auto job = impl.jobs.GetJob(request);
    if (!job.ok()) return SendError(res, job.status());
    int64_t after = 0;
    if (req.has_header("Last-Event-ID")) {
      const std::string id = req.get_header_value("Last-Event-ID");
      if (!absl::SimpleAtoi(id, &after) || after < 0) {
        return SendError(res, absl::InvalidArgumentError(
                                  "header 'Last-Event-ID' must be an event's sequence number"));
      }
    } else {
      auto param = IntParam(req, "after", 0, 0, INT64_MAX);
      if (!param.ok()) return SendError(res, param.status());
      after = *param;
    }
    if (impl.open_sse.fetch_add(1) >= impl.options.max_sse_connections) {
      impl.open_sse.fetch_sub(1);
      return SendError(res, absl::UnavailableError(absl::StrCat(
                                "--http_max_sse_connections (", impl.options.max_sse_connections,
                                ") event streams are open; try again later")));
    }
    const int64_t job_id = *ParseJobName("path", job->name());
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Accel-Buffering", "no");
    res.set_chunked_content_provider(
        "text/event-stream",
        [&impl, job_id, after](size_t, httplib::DataSink& sink) {
          FollowJobEvents(impl.store, impl.streams, job_id, after, impl.stopping,
                          impl.options.sse_keepalive_ms, [&](absl::string_view bytes) {
                            return sink.is_writable() && sink.write(bytes.data(), bytes.size());
                          });
          sink.done();
          return true;
        },
        [&impl](bool) { impl.open_sse.fetch_sub(1); });
  });
}

}  // namespace

HttpServer::HttpServer(Store& store, Library& library, Jobs& jobs, StreamRegistry& streams,
                       HttpOptions options)
    : impl_(new Impl{store, library, jobs, streams, std::move(options)}),
      server_(std::make_unique<httplib::Server>()) {}

HttpServer::~HttpServer() { Shutdown(); }

absl::StatusOr<int> HttpServer::Start(const std::string& listen) {
  const size_t colon = listen.rfind(':');
  int port = -1;
  if (colon == std::string::npos || !absl::SimpleAtoi(listen.substr(colon + 1), &port) ||
      port < 0 || port > 65535) {
    return absl::InvalidArgumentError(
        absl::StrCat("--http_listen must be HOST:PORT, not '", listen, "'"));
  }
  std::string host = listen.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  httplib::Server& server = *server_;
  const int threads = impl_->options.max_sse_connections + impl_->options.json_threads;
  server.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  server.set_payload_max_length(impl_->options.max_body_bytes);
  server.set_keep_alive_timeout(5);
  Impl& impl = *impl_;
  server.set_pre_routing_handler([&impl](const httplib::Request& req, httplib::Response& res) {
    if (!absl::StartsWith(req.path, "/api/")) return httplib::Server::HandlerResponse::Unhandled;
    if (impl.stopping.load()) {
      SendError(res, absl::UnavailableError("the server is shutting down"));
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!Authorized(impl, req)) {
      SendError(res, absl::UnauthenticatedError(
                         "missing or wrong 'Authorization: Bearer <token>' header (or "
                         "'access_token' query parameter)"));
      res.set_header("WWW-Authenticate", "Bearer");
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  AddApiRoutes(server, impl);
  if (!impl.options.static_dir.empty()) {
    if (!server.set_mount_point("/", impl.options.static_dir)) {
      return absl::NotFoundError(
          absl::StrCat("--http_static_dir ", impl.options.static_dir, " is not a directory"));
    }
  }
  server.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;
    const std::string what =
        res.status == 404 ? absl::StrCat("no route for ", req.method, " ", req.path.substr(0, 200))
                          : "bad request";
    nlohmann::json body = {{"error",
                            {{"code", res.status},
                             {"status", res.status == 404 ? "NOT_FOUND" : "INVALID_ARGUMENT"},
                             {"message", what}}}};
    if (res.status == 413) {
      body["error"]["message"] = "the request body is larger than --http_max_body_bytes";
      body["error"]["status"] = "RESOURCE_EXHAUSTED";
    }
    res.set_content(body.dump(), "application/json");
  });
  const int bound =
      port == 0 ? server.bind_to_any_port(host) : (server.bind_to_port(host, port) ? port : -1);
  if (bound <= 0) return absl::UnavailableError(absl::StrCat("cannot listen on ", listen));
  thread_ = std::thread([&server] { server.listen_after_bind(); });
  return bound;
}

void HttpServer::Shutdown() {
  if (!thread_.joinable()) return;
  impl_->stopping.store(true);
  impl_->streams.WakeAll();
  server_->stop();
  thread_.join();
}

}  // namespace policy_reuse::server::http
