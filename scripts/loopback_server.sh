# Sourced by the picture scripts: start_loopback_server starts build/bin/deformd on a free
# loopback port (metrics off) and waits until it answers health checks; it sets
# LOOPBACK_SERVER (HOST:PORT) and LOOPBACK_SERVER_PID. stop_loopback_server ends it.
start_loopback_server() {
  local port
  port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
  LOOPBACK_SERVER=127.0.0.1:$port
  ./build/bin/deformd --address "$LOOPBACK_SERVER" --metrics-address "" --log-level warn &
  LOOPBACK_SERVER_PID=$!
  for _ in $(seq 50); do
    ./build/bin/deformctl --server "$LOOPBACK_SERVER" health >/dev/null 2>&1 && return 0
    sleep 0.1
  done
  echo "deformd on $LOOPBACK_SERVER did not answer health checks" >&2
  return 1
}

stop_loopback_server() {
  [[ -n ${LOOPBACK_SERVER_PID:-} ]] || return 0
  kill "$LOOPBACK_SERVER_PID" 2>/dev/null || true
  wait "$LOOPBACK_SERVER_PID" 2>/dev/null || true
}
