#!/usr/bin/env bash
# Starts, inspects and stops a whole replicated layout on loopback: one Redis, N deformd replicas
# sharing it (--redis, one --replica-id each) and nginx in front (deploy/nginx.conf.in), plus a
# health watcher that takes a replica out of nginx's upstream while its gRPC health check fails
# and puts it back when it answers again. Used by hand and by the replica tests.
#
#   scripts/cluster.sh up [--dir D] [--replicas N] [--port P] [-- DEFORMD_ARGS...]
#   scripts/cluster.sh status --dir D
#   scripts/cluster.sh restart --dir D K     SIGTERM replica K (1-based), wait, start it again
#   scripts/cluster.sh start-replica --dir D K / stop-replica --dir D K [SIGNAL]
#   scripts/cluster.sh restart-redis --dir D
#   scripts/cluster.sh down --dir D
#
# `up` prints the balancer's address and writes D/cluster.env (BALANCER, REDIS, REPLICAS=N,
# REPLICA_K=host:port); pids are in D/*.pid, logs in D/*.log. Binaries: $DEFORMD and $DEFORMCTL
# (default build/bin/), $REDIS_SERVER, $NGINX.
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
DEFORMD=${DEFORMD:-$root/build/bin/deformd}
DEFORMCTL=${DEFORMCTL:-$root/build/bin/deformctl}
REDIS_SERVER=${REDIS_SERVER:-redis-server}
NGINX=${NGINX:-/usr/sbin/nginx}

die() {
  echo "cluster.sh: $*" >&2
  exit 1
}

free_port() {
  python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

usage() {
  sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'
}

cmd=${1:-}
[[ -n $cmd ]] || {
  usage
  exit 2
}
shift
dir="" replicas=3 port="" arg=""
extra=()
while [[ $# -gt 0 ]]; do
  case $1 in
    --dir) dir=$2; shift 2 ;;
    --replicas) replicas=$2; shift 2 ;;
    --port) port=$2; shift 2 ;;
    -h | --help) usage; exit 0 ;;
    --) shift; extra=("$@"); break ;;
    *) arg=$1; shift ;;
  esac
done

load_env() {
  [[ -n $dir && -f $dir/cluster.env ]] || die "no cluster in '${dir:-?}' (run: cluster.sh up --dir D)"
  # shellcheck disable=SC1091
  source "$dir/cluster.env"
}

alive() { [[ -f $1 ]] && kill -0 "$(cat "$1")" 2>/dev/null; }

wait_healthy() {  # address, seconds
  local deadline=$((SECONDS + $2))
  while ((SECONDS < deadline)); do
    "$DEFORMCTL" --server "$1" health >/dev/null 2>&1 && return 0
    sleep 0.1
  done
  return 1
}

start_replica() {  # K
  local k=$1 addr_var="REPLICA_$1"
  local addr=${!addr_var}
  local args=()
  [[ -f $dir/deformd.args ]] && mapfile -t args <"$dir/deformd.args"
  "$DEFORMD" --address "$addr" --metrics-address "" --redis "$REDIS" --replica-id "r$k" \
    "${args[@]}" >>"$dir/replica-$k.log" 2>&1 &
  echo $! >"$dir/replica-$k.pid"
  wait_healthy "$addr" 60 || die "replica $k on $addr did not turn healthy (see $dir/replica-$k.log)"
}

stop_replica() {  # K [signal]
  local pidfile=$dir/replica-$1.pid sig=${2:-TERM}
  alive "$pidfile" || return 0
  local pid
  pid=$(cat "$pidfile")
  kill -s "$sig" "$pid" 2>/dev/null || true
  for _ in $(seq 300); do
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.05
  done
  kill -0 "$pid" 2>/dev/null && kill -9 "$pid" 2>/dev/null || true
  rm -f "$pidfile"
}

start_redis() {
  "$REDIS_SERVER" --port "${REDIS##*:}" --bind 127.0.0.1 --save '' --appendonly no \
    --daemonize no --logfile "$dir/redis.log" &
  echo $! >"$dir/redis.pid"
  for _ in $(seq 100); do
    python3 - "${REDIS##*:}" <<'EOF' 2>/dev/null && return 0
import socket, sys
s = socket.create_connection(("127.0.0.1", int(sys.argv[1])), timeout=0.2)
s.sendall(b"PING\r\n")
sys.exit(0 if s.recv(16).startswith(b"+PONG") else 1)
EOF
    sleep 0.05
  done
  die "redis on $REDIS did not answer"
}

# Renders nginx.conf with the replicas listed in $dir/down marked `down` (consistent hashing
# keeps every other session where it is).
render_nginx() {
  local lines="" k addr_var mark
  for k in $(seq "$REPLICAS"); do
    addr_var="REPLICA_$k"
    mark=""
    grep -qx "$k" "$dir/down" 2>/dev/null && mark=" down"
    lines+="    server ${!addr_var} max_fails=1 fail_timeout=2s${mark};"$'\n'
  done
  local user=""
  [[ $(id -u) == 0 ]] && user="user root;"
  python3 - "$root/deploy/nginx.conf.in" "$dir/nginx.conf" "$dir" "$BALANCER" "$lines" "$user" <<'EOF'
import sys
src, out, prefix, listen, upstreams, user = sys.argv[1:7]
text = open(src).read()
for k, v in (("@PREFIX@", prefix), ("@LISTEN@", listen), ("@UPSTREAMS@", upstreams.rstrip("\n")),
             ("@USER@", user)):
    text = text.replace(k, v)
open(out + ".tmp", "w").write(text)
EOF
  mv "$dir/nginx.conf.tmp" "$dir/nginx.conf"
}

# Polls every replica's health twice a second; a change reloads nginx.
watch_health() {
  while alive "$dir/nginx.pid"; do
    local down="" k addr_var
    for k in $(seq "$REPLICAS"); do
      addr_var="REPLICA_$k"
      timeout 2 "$DEFORMCTL" --server "${!addr_var}" --timeout 1 health >/dev/null 2>&1 ||
        down+="$k"$'\n'
    done
    if [[ $(printf '%s' "$down") != "$(cat "$dir/down" 2>/dev/null)" ]]; then
      printf '%s' "$down" >"$dir/down"
      render_nginx
      "$NGINX" -p "$dir" -c "$dir/nginx.conf" -s reload 2>>"$dir/watch.log" || true
      echo "$(date -u +%FT%TZ) down: $(echo "$down" | tr '\n' ' ')" >>"$dir/watch.log"
    fi
    sleep 0.5
  done
}

case $cmd in
  up)
    [[ -n $dir ]] || dir=$(mktemp -d /tmp/deform-cluster.XXXXXX)
    mkdir -p "$dir"/client_body "$dir"/proxy "$dir"/fastcgi "$dir"/uwsgi "$dir"/scgi
    dir=$(cd "$dir" && pwd)
    [[ -x $DEFORMD ]] || die "no deformd at $DEFORMD (build first: scripts/build.sh)"
    command -v "$REDIS_SERVER" >/dev/null || die "no redis-server (scripts/install-deps.sh)"
    [[ -x $NGINX ]] || die "no nginx at $NGINX (scripts/install-deps.sh)"
    {
      echo "BALANCER=127.0.0.1:${port:-$(free_port)}"
      echo "REDIS=127.0.0.1:$(free_port)"
      echo "REPLICAS=$replicas"
      for k in $(seq "$replicas"); do echo "REPLICA_$k=127.0.0.1:$(free_port)"; done
    } >"$dir/cluster.env"
    printf '%s\n' "${extra[@]}" >"$dir/deformd.args"
    [[ ${#extra[@]} -gt 0 ]] || : >"$dir/deformd.args"
    : >"$dir/down"
    load_env
    start_redis
    for k in $(seq "$REPLICAS"); do start_replica "$k"; done
    render_nginx
    "$NGINX" -p "$dir" -c "$dir/nginx.conf" || die "nginx did not start (see $dir/nginx-error.log)"
    for _ in $(seq 100); do
      [[ -f $dir/nginx.pid ]] && break
      sleep 0.05
    done
    watch_health </dev/null >/dev/null 2>&1 &
    echo $! >"$dir/watch.pid"
    wait_healthy "$BALANCER" 30 || die "the balancer on $BALANCER does not answer"
    echo "cluster up in $dir: balancer $BALANCER, redis $REDIS, $REPLICAS replicas"
    ;;
  status)
    load_env
    echo "balancer $BALANCER ($(alive "$dir/nginx.pid" && echo running || echo stopped))"
    echo "redis    $REDIS ($(alive "$dir/redis.pid" && echo running || echo stopped))"
    for k in $(seq "$REPLICAS"); do
      addr_var="REPLICA_$k"
      state=stopped
      alive "$dir/replica-$k.pid" && state=running
      grep -qx "$k" "$dir/down" 2>/dev/null && state+=", out of the balancer"
      echo "replica $k ${!addr_var} ($state)"
    done
    ;;
  start-replica)
    load_env
    start_replica "$arg"
    ;;
  stop-replica)
    load_env
    stop_replica "$arg" "${extra[0]:-TERM}"
    ;;
  restart)
    load_env
    stop_replica "$arg" TERM
    start_replica "$arg"
    ;;
  restart-redis)
    load_env
    alive "$dir/redis.pid" && kill "$(cat "$dir/redis.pid")"
    sleep 0.2
    start_redis
    ;;
  down)
    load_env
    alive "$dir/watch.pid" && kill "$(cat "$dir/watch.pid")" 2>/dev/null || true
    alive "$dir/nginx.pid" && "$NGINX" -p "$dir" -c "$dir/nginx.conf" -s quit 2>/dev/null || true
    for k in $(seq "$REPLICAS"); do stop_replica "$k" TERM; done
    alive "$dir/redis.pid" && kill "$(cat "$dir/redis.pid")" 2>/dev/null || true
    echo "cluster in $dir stopped"
    ;;
  *)
    usage
    exit 2
    ;;
esac
