# The Secret both manifests read: the API token and, for the PostgreSQL
# Deployment, the database's URI and password. An example to fill in, not
# to apply as is; better, create it from files:
#
#   kubectl create secret generic prserver \
#     --from-file=token=./prserver_token \
#     --from-literal=postgres-uri=postgresql://prserver@postgres:5432/policy_reuse \
#     --from-file=postgres-password=./postgres_password
#
# The URI holds no password (prserver refuses one there, as every local user
# can read a command line); libpq takes it from PGPASSWORD.
apiVersion: v1
kind: Secret
metadata:
  name: prserver
  labels:
    app.kubernetes.io/name: prserver
type: Opaque
stringData:
  token: "replace-with-the-output-of-openssl-rand-hex-32"
  postgres-uri: "postgresql://prserver@postgres:5432/policy_reuse"
  postgres-password: "replace-with-the-database-password"
