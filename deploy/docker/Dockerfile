# prserver in a container image, built by the same two scripts CI runs
# (.ci/run -> deploy/test.sh): deploy/setup.sh installs the Debian packages,
# deploy/build.sh compiles. The runtime stage has only the shared libraries
# prserver and prclient load (runtime-packages.txt), runs as a user of its
# own, and keeps the SQLite file in a volume. From the repository root:
#
#   docker build -f deploy/docker/Dockerfile -t policy-reuse/prserver .
#   docker run -d -p 50051:50051 -v prserver-data:/var/lib/prserver \
#     -e PRSERVER_TOKEN="$(cat token)" policy-reuse/prserver
#
# deploy/README.md has the rest (compose, Kubernetes, what was verified).
# tests/deploy/deploy_lint.sh checks this file against the scripts and the
# package lists.

FROM debian:bookworm AS build
WORKDIR /src
COPY . .
# setup.sh also installs what only the tests need (PostgreSQL, clang,
# chromium): this stage is thrown away, and it is the setup CI proves.
RUN bash deploy/setup.sh
RUN BUILD_JOBS=2 bash deploy/build.sh prserver prclient web

FROM debian:bookworm AS runtime
COPY deploy/docker/runtime-packages.txt /tmp/runtime-packages.txt
RUN apt-get update -qq \
    && grep -v '^#' /tmp/runtime-packages.txt | DEBIAN_FRONTEND=noninteractive \
       xargs apt-get install -y -qq --no-install-recommends \
    && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt
# A user of its own (a fixed uid, so volumes and Kubernetes' runAsUser can
# name it); the data directory is its only writable place, mode 0700 as
# prserver makes it.
RUN useradd --system --uid 10001 --user-group --home-dir /var/lib/prserver \
      --shell /usr/sbin/nologin prserver \
    && install -d -o prserver -g prserver -m 0700 /var/lib/prserver
COPY --from=build /src/build/server/prserver /src/build/client/prclient /usr/local/bin/
COPY --from=build /src/build/web/dist /usr/local/share/prserver/web
USER prserver
WORKDIR /var/lib/prserver
VOLUME ["/var/lib/prserver"]
# gRPC (and, with --http_listen=0.0.0.0:8080, the dashboard).
EXPOSE 50051
# prserver answers grpc.health.v1 itself; `prserver health` asks it.
HEALTHCHECK --interval=15s --timeout=5s --start-period=20s --retries=3 \
  CMD ["prserver", "health", "--address=127.0.0.1:50051"]
# SIGTERM (docker stop) is prserver's graceful stop: running jobs
# checkpoint and resume on the next start. Give it more than the default
# 10 s: docker stop -t 30, or stop_grace_period in compose.
STOPSIGNAL SIGTERM
ENTRYPOINT ["prserver"]
# A non-loopback address needs a token: PRSERVER_TOKEN, or
# --auth_token_file (compose and Kubernetes mount one). Without either,
# prserver refuses to start, saying so.
CMD ["--listen=0.0.0.0:50051", "--db=/var/lib/prserver/policy-reuse.db", \
     "--http_static_dir=/usr/local/share/prserver/web"]
