# deploy/'s Dockerfile, Compose file, Kubernetes manifests and systemd unit:
# linted, and checked against CI's scripts and the built prserver and
# prclient (their flags, the libraries they load, the health check). No
# container daemon or cluster needed; a few seconds.
# In a sanitized tree (deploy/sanitize.sh) the binaries link other libraries
# than the image's Release build, so their package check is skipped there.
add_test(NAME deploy_lint
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy_lint.sh ${PROJECT_SOURCE_DIR}
                 ${PROJECT_BINARY_DIR} "${PR_SANITIZER}")
set_tests_properties(deploy_lint PROPERTIES TIMEOUT 60 LABELS deploy)
