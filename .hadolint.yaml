# hadolint (make lint-docker, run in CI). DL3008 asks for exact apt versions: the base image tag
# already fixes the distribution release, and exact Debian/Ubuntu pins stop building at the next
# security update, so the images pin the release and not the packages.
ignored:
  - DL3008
failure-threshold: warning
