# PostgreSQL and three prserver replicas on it, the API token and the
# database password from Docker secrets. From this directory, once:
#
#   mkdir -m 700 secrets
#   openssl rand -hex 32 > secrets/prserver_token
#   openssl rand -hex 24 > secrets/postgres_password
#   chmod 444 secrets/*
#   docker compose up -d --build
#
# Compose bind-mounts file secrets with their host owner and mode (its
# uid/gid/mode settings do not apply to them), so the files must be readable
# by the containers' users (prserver 10001, postgres 999); the 0700
# directory keeps other users of the host out.
#
# The replicas serve on host ports 50051-50053 (prclient -s 127.0.0.1:50051
# --token "$(cat secrets/prserver_token)"); they share the database's queue
# (leases: the README's *Replicas*).
name: policy-reuse

services:
  postgres:
    image: postgres:15-bookworm
    environment:
      POSTGRES_USER: prserver
      POSTGRES_DB: policy_reuse
      POSTGRES_PASSWORD_FILE: /run/secrets/postgres_password
    secrets:
      - postgres_password
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "prserver", "-d", "policy_reuse"]
      interval: 5s
      timeout: 5s
      retries: 10
    restart: unless-stopped

  prserver:
    build:
      context: ../..
      dockerfile: deploy/docker/Dockerfile
    image: policy-reuse/prserver:latest
    deploy:
      replicas: 3
      resources:
        limits:
          cpus: "2"
          memory: 2g
    depends_on:
      postgres:
        condition: service_healthy
    secrets:
      - prserver_token
      - postgres_password
    # libpq reads the password from PGPASSWORD, set here from the secret
    # file in the process's own environment (not the container's
    # configuration, which `docker inspect` shows); the token is read from
    # its file by prserver itself.
    entrypoint: ["/bin/sh", "-c"]
    command:
      - >-
        PGPASSWORD="$$(cat /run/secrets/postgres_password)" exec prserver
        --listen=0.0.0.0:50051
        --db=postgresql://prserver@postgres:5432/policy_reuse
        --auth_token_file=/run/secrets/prserver_token
        --max_job_memory_bytes=1073741824
    ports:
      - "50051-50053:50051"
    stop_grace_period: 30s
    restart: unless-stopped

  # The single-server alternative on the image's SQLite volume:
  #   docker compose --profile sqlite up -d prserver-sqlite
  prserver-sqlite:
    profiles: ["sqlite"]
    image: policy-reuse/prserver:latest
    secrets:
      - prserver_token
    command:
      - --listen=0.0.0.0:50051
      - --db=/var/lib/prserver/policy-reuse.db
      - --auth_token_file=/run/secrets/prserver_token
    volumes:
      - prserver-data:/var/lib/prserver
    ports:
      - "50061:50051"
    stop_grace_period: 30s
    restart: unless-stopped

secrets:
  prserver_token:
    file: ./secrets/prserver_token
  postgres_password:
    file: ./secrets/postgres_password

volumes:
  postgres-data:
  prserver-data:
