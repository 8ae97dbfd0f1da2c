# docker/daemon.sh, sourced by test.sh and demo.sh: a Docker daemon to talk to, and the builds
# both make.
#
#   docker_daemon DIR   the daemon that answers (DOCKER_HOST, or the default socket), or else one
#                       of our own with every file under DIR (no bridge, no firewall changes:
#                       ../shared/containers.md); sets DOCKER_HOST and own_dockerd (its pid, or
#                       empty). Exit status 77 where neither is possible (not root, no dockerd).
#   stop_docker_daemon  stops ours, if any, and unmounts what it left mounted under DIR.
own_dockerd=""
own_dockerd_dir=""

docker_daemon() {
  local dir=$1
  docker info >/dev/null 2>&1 && return 0
  if [[ $(id -u) -ne 0 ]] || ! command -v dockerd >/dev/null; then
    echo "no Docker daemon answers, and this user cannot start one (root and dockerd are needed)" >&2
    return 77
  fi
  mkdir -p "$dir"
  own_dockerd_dir=$(cd "$dir" && pwd)
  dockerd --host "unix://$own_dockerd_dir/docker.sock" --data-root "$own_dockerd_dir/data" --exec-root "$own_dockerd_dir/exec" \
    --pidfile "$own_dockerd_dir/dockerd.pid" --iptables=false --ip-forward=false --bridge=none > "$own_dockerd_dir/dockerd.log" 2>&1 &
  own_dockerd=$!
  export DOCKER_HOST="unix://$own_dockerd_dir/docker.sock"
  for _ in $(seq 300); do
    docker info >/dev/null 2>&1 && return 0
    if ! kill -0 "$own_dockerd" 2>/dev/null; then
      tail -20 "$own_dockerd_dir/dockerd.log" >&2
      echo "dockerd did not start (its log: $own_dockerd_dir/dockerd.log)" >&2
      own_dockerd=""
      return 1
    fi
    sleep 0.1
  done
  tail -20 "$own_dockerd_dir/dockerd.log" >&2
  echo "dockerd did not answer within 30 s" >&2
  return 1
}

stop_docker_daemon() {
  [[ -n "$own_dockerd" ]] || return 0
  kill "$own_dockerd" 2>/dev/null
  for _ in $(seq 150); do kill -0 "$own_dockerd" 2>/dev/null || break; sleep 0.1; done
  kill -9 "$own_dockerd" 2>/dev/null
  # Its overlay layers and exec root, should it have died with them mounted.
  grep -o " $own_dockerd_dir/[^ ]*" /proc/mounts | sort -r | xargs -r -n1 umount -l 2>/dev/null
  own_dockerd=""
  return 0
}

# docker_build TAG DOCKERFILE CONTEXT LOG [ARGS...]: the classic builder with host networking
# (without a bridge a RUN step has no network otherwise); its output in LOG, the tail on failure.
docker_build() {
  local tag=$1 file=$2 context=$3 log=$4
  shift 4
  if ! DOCKER_BUILDKIT=0 docker build --network host --force-rm -t "$tag" -f "$file" "$@" "$context" > "$log" 2>&1; then
    tail -30 "$log" >&2
    echo "building $tag from $file failed (the whole log: $log)" >&2
    return 1
  fi
}

# stage_programs BUILD_DIR DIR: the prefix cmake --install makes from a build tree here, in
# DIR/membrane, with DIR/Dockerfile making an image of it alone (the run image's PROGRAMS).
stage_programs() {
  mkdir -p "$2"
  cmake --install "$1" --prefix "$2/membrane" > "$2/install.log"
  printf 'FROM scratch\nCOPY membrane /opt/membrane\n' > "$2/Dockerfile"
}
