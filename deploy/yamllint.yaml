# yamllint's rules for deploy/ (tests/deploy/deploy_lint.sh runs it with
# --strict): its defaults, with the repository's line length, and without
# the leading "---", which neither Compose files nor single-document
# manifests need.
extends: default
rules:
  line-length:
    max: 100
  document-start: disable
