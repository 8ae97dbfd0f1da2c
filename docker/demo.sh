#!/usr/bin/env bash
# docker/demo.sh: the main job in containers, one command on a fresh Debian 12 machine (root):
# installs what it needs (.ci/deps), uses the Docker daemon that answers or starts one of its own
# (its images under build/docker, kept for the next run), builds the base image from Debian's
# packages, compiles membrane in a container and makes the slim run image, then brings up the
# compose scene (docker/docker-compose.yml): a coordinator, two actors and a viewer, each in its
# own container on a loopback address of its own. Creates a session of scenes/observed-sphere.json
# through REST, prints the observer page's address and the owner token, and runs until Ctrl-C or
# for --seconds S; then stops the containers (each peer prints its JSON summary: out/docker/).
#
#   bash docker/demo.sh                  # until Ctrl-C; the page: http://127.77.0.2:8080/#SESSION
#   bash docker/demo.sh --seconds 30     # a bounded run
#   bash docker/demo.sh --prebuilt build/release   # the programs of a build tree here, not compiled again
set -euo pipefail
cd "$(dirname "$0")/.."
source docker/daemon.sh

seconds="" prebuilt=""
while (($#)); do
  case "$1" in
    --seconds) seconds="${2:?--seconds takes whole seconds}"; shift 2 ;;
    --prebuilt) prebuilt="${2:?--prebuilt takes a build directory}"; shift 2 ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *) echo "demo: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
if [[ -n "$seconds" && ! "$seconds" =~ ^[0-9]+$ ]]; then echo "demo: --seconds takes whole seconds, got $seconds" >&2; exit 2; fi

bash .ci/deps
export MEMBRANE_NET="${MEMBRANE_NET:-127.77.0}" MEMBRANE_PORT="${MEMBRANE_PORT:-8080}" MEMBRANE_IMAGE=membrane:latest
export MEMBRANE_SESSION="" MEMBRANE_TOKEN=""
compose=(docker-compose --ansi never -f docker/docker-compose.yml -p membrane-demo)
url="http://$MEMBRANE_NET.2:$MEMBRANE_PORT"
out=out/docker

stop() {
  set +e
  if [[ -n "$MEMBRANE_SESSION" ]]; then
    "${compose[@]}" stop -t 10 actor-a actor-b viewer >/dev/null 2>&1
    for service in actor-a actor-b viewer; do
      id=$("${compose[@]}" ps -q "$service" 2>/dev/null)
      [[ -n "$id" ]] && docker logs "$id" > "$out/$service.json" 2> "$out/$service.log"
    done
  fi
  "${compose[@]}" down --volumes --timeout 10 >/dev/null 2>&1
  stop_docker_daemon
}

rc=0
docker_daemon build/docker || rc=$?
((rc == 0)) || { echo "demo: no Docker daemon to run containers with" >&2; exit 1; }
trap 'stop; exit 130' INT TERM
trap 'stop' EXIT

bash docker/base-image.sh
build() {  # build TAG DOCKERFILE CONTEXT [ARGS...]
  echo "demo: building $1 ($2)"
  docker_build "$1" "$2" "$3" "${TMPDIR:-/tmp}/membrane-demo-build.log" "${@:4}"
}
if [[ -n "$prebuilt" ]]; then
  stage=$(mktemp -d)
  stage_programs "$prebuilt" "$stage"
  build membrane-programs:latest "$stage/Dockerfile" "$stage"
  rm -rf "$stage"
  build membrane:latest docker/Dockerfile docker --build-arg PROGRAMS=membrane-programs:latest
else
  build membrane-build:latest docker/build.Dockerfile .   # the compile: minutes, the first time
  build membrane:latest docker/Dockerfile docker --build-arg PROGRAMS=membrane-build:latest
fi

rm -rf "$out" && mkdir -p "$out"
"${compose[@]}" up -d coordinator
for _ in $(seq 100); do curl -sf "$url/healthz" >/dev/null && break; sleep 0.2; done
curl -sf "$url/healthz" >/dev/null || { "${compose[@]}" logs coordinator >&2; echo "demo: the coordinator did not start" >&2; exit 1; }
created=$(python3 -c 'import json,sys; print(json.dumps({"scene": json.load(open(sys.argv[1]))}))' scenes/observed-sphere.json |
  curl -sf -X POST "$url/api/v1/sessions" -H 'Content-Type: application/json' --data-binary @-)
session=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["session"]["id"])' "$created")
token=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["owner_token"])' "$created")
export MEMBRANE_SESSION="$session" MEMBRANE_TOKEN="$token"
"${compose[@]}" up -d actor-a actor-b viewer

echo
echo "membrane in containers: session $session of scenes/observed-sphere.json, two actors and a viewer"
echo "  observer page:  $url/#$session"
echo "  owner token:    $token   (paste it into the page to poke with a click)"
echo "  containers:     ${compose[*]} ps"
[[ -z "$seconds" ]] && echo "  Ctrl-C stops everything"
echo
/usr/bin/python3 .ci/demo_frames.py "$url" "$session" "$out" 3 || echo "demo: watching frames failed (see above)" >&2

if [[ -n "$seconds" ]]; then
  end=$((SECONDS + seconds))
  while ((SECONDS < end)); do sleep 1; done
else
  while true; do sleep 1; done
fi
stop
trap - EXIT INT TERM
echo "membrane: done; $out/ has each peer's JSON lines and log, and three frames"
ls "$out"
