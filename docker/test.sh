#!/usr/bin/env bash
# docker/test.sh: the containerised test (ctest label container). Uses the Docker daemon that
# answers (DOCKER_HOST, or the default socket), or starts one of its own (no bridge, no firewall
# changes: ../shared/containers.md) and stops it at the end. Builds the base image from Debian's
# packages, the programs and the run image, checks the run image (its size, no test or benchmark
# library, a user other than root), then brings the compose scene up and drives it through
# REST and WebSockets (docker/check_scene.py: the session, the partition, pokes, frames, a killed
# actor, a restarted coordinator). At the end it leaves no container, volume or image it made,
# no build cache of its own, and no daemon of its own running. Exit status 0 only when every
# check held; 77 when this machine cannot run containers at all (not root, no dockerd).
#
#   bash docker/test.sh                       # the programs compiled in a container (build.Dockerfile)
#   bash docker/test.sh --prebuilt build/ci   # the programs of a build tree here (what CI does: it compiled them already)
set -euo pipefail
cd "$(dirname "$0")/.."
source docker/daemon.sh

prebuilt=""
while (($#)); do
  case "$1" in
    --prebuilt) prebuilt="${2:?--prebuilt takes a build directory}"; shift 2 ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *) echo "container test: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
if [[ -n "$prebuilt" && ! -x "$prebuilt/peer/cli/membrane-peer" ]]; then
  echo "container test: $prebuilt has no peer/cli/membrane-peer: build it first" >&2
  exit 2
fi
for tool in docker docker-compose debootstrap; do
  command -v "$tool" >/dev/null || { echo "container test: $tool is not installed (bash .ci/deps installs it)" >&2; exit 1; }
done

run_id="$$-$(date +%s)"
work=$(mktemp -d "${TMPDIR:-/tmp}/membrane-container-test.XXXXXX")
project="membrane-test-$$"
export MEMBRANE_IMAGE="membrane-test:$run_id"
export MEMBRANE_NET="${MEMBRANE_NET:-127.78.0}" MEMBRANE_PORT="${MEMBRANE_PORT:-18080}"
compose=(docker-compose --ansi never -f docker/docker-compose.yml -p "$project")
made_images=()
images_before="" volumes_before=""

cleanup() {
  local rc=$?
  set +e
  if docker info >/dev/null 2>&1; then
    MEMBRANE_SESSION="" MEMBRANE_TOKEN="" "${compose[@]}" down --volumes --timeout 5 >/dev/null 2>&1
    # The images this run made, newest first; the classic builder's intermediate images (its
    # cache) are their untagged parents and go with them.
    for ((i = ${#made_images[@]} - 1; i >= 0; i--)); do docker rmi -f "${made_images[i]}" >/dev/null 2>&1; done
    left=$(docker ps -a --filter "label=com.docker.compose.project=$project" -q)
    [[ -n "$left" ]] && echo "container test: containers left behind: $left" >&2 && rc=1
    left=$(comm -13 <(echo "$volumes_before") <(docker volume ls -q | sort -u))
    [[ -n "$left" ]] && echo "container test: volumes left behind: $(tr '\n' ' ' <<<"$left")" >&2 && rc=1
    left=$(comm -13 <(echo "$images_before") <(docker images -aq | sort -u))
    [[ -n "$left" ]] && echo "container test: images (or build cache) left behind: $(tr '\n' ' ' <<<"$left")" >&2 && rc=1
  fi
  stop_docker_daemon
  rm -rf "$work"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# The daemon: the one that answers, or one of our own (its images, layers and cache all in $work).
daemon_rc=0
docker_daemon "$work/docker" || daemon_rc=$?
if ((daemon_rc == 77)); then echo "container test: skipped" >&2; exit 77; fi
((daemon_rc == 0)) || { echo "container test: no Docker daemon" >&2; exit 1; }
[[ -n "$own_dockerd" ]] && echo "container test: a Docker daemon of its own (pid $own_dockerd, data in $work/docker)"
images_before=$(docker images -aq | sort -u)  # what the test must leave as it found it
volumes_before=$(docker volume ls -q | sort -u)

build() {  # build TAG DOCKERFILE CONTEXT [ARGS...], remembered for the cleanup
  local tag=$1 started=$SECONDS
  made_images+=("$tag")
  docker_build "$1" "$2" "$3" "$work/build-${tag//[:\/]/-}.log" "${@:4}" || exit 1
  echo "container test: $tag built in $((SECONDS - started)) s"
}

if ! docker image inspect membrane-base:bookworm >/dev/null 2>&1; then
  made_images+=(membrane-base:bookworm)
  started=$SECONDS
  bash docker/base-image.sh
  echo "container test: base image made in $((SECONDS - started)) s"
fi

if [[ -n "$prebuilt" ]]; then
  # The build tree's programs, for the run image's COPY --from (the same Debian 12 packages on both sides).
  stage_programs "$prebuilt" "$work/programs"
  programs="membrane-test-programs:$run_id"
  build "$programs" "$work/programs/Dockerfile" "$work/programs"
else
  programs="membrane-test-build:$run_id"
  build "$programs" docker/build.Dockerfile .
fi
build "$MEMBRANE_IMAGE" docker/Dockerfile docker --build-arg "PROGRAMS=$programs"

# The run image: its size, its user, what it holds.
size=$(docker image inspect -f '{{.Size}}' "$MEMBRANE_IMAGE")
# (Without a bridge, docker run warns that IPv4 forwarding is off: true, and beside the point.)
quiet() { "$@" 2> >(grep -v 'IPv4 forwarding is disabled' >&2); }
user=$(quiet docker run --rm --network none "$MEMBRANE_IMAGE" id -un)
packages=$(quiet docker run --rm --network none "$MEMBRANE_IMAGE" dpkg-query -W -f '${Package}\n')
status=0
if [[ "$user" == root ]]; then echo "FAIL: the run image runs as root" >&2; status=1; fi
forbidden=$(grep -E '^(libopenmesh.*|libmetis-dev|libboost.*|libgtest.*|libgmock.*|googletest|libbenchmark.*|gnuplot.*|(gcc|g\+\+|cpp|cmake|clang)(-[0-9]+)?|.*-dev)$' <<<"$packages" || true)
if [[ -n "$forbidden" ]]; then echo "FAIL: the run image holds build, test or benchmark packages: $(tr '\n' ' ' <<<"$forbidden")" >&2; status=1; fi
# What the two programs link by name (ELF NEEDED), read from the image's own files.
container_id=$(quiet docker create "$MEMBRANE_IMAGE")
docker cp "$container_id:/opt/membrane/bin" "$work/bin" >/dev/null
docker rm -v "$container_id" >/dev/null  # -v: the anonymous volume of VOLUME too
needed=$(for b in "$work"/bin/*; do readelf -d "$b" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p'; done | sort -u | tr '\n' ' ')
if grep -qiE 'metis|openmesh|boost|gtest|benchmark' <<<"$needed"; then echo "FAIL: the programs link $needed" >&2; status=1; fi
metis=$(grep -c '^libmetis5$' <<<"$packages" || true)
echo "container test: run image $MEMBRANE_IMAGE: $(awk '{printf "%.0f MB", $1 / 1e6}' <<<"$size"), user $user, $(wc -l <<<"$packages") packages;" \
  "the programs link: $needed(METIS present only as libcholmod3's dependency: $metis)"
echo "{\"container_image\": \"run\", \"bytes\": $size, \"user\": \"$user\", \"packages\": $(wc -l <<<"$packages")}"
((status == 0)) || exit 1

/usr/bin/python3 docker/check_scene.py docker/docker-compose.yml "$project" scenes/observed-sphere.json
echo "container test: every check held"
