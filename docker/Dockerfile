# deformd in a container. Build from the repository root:
#   docker build -f docker/Dockerfile -t deformd .
#   docker run --rm -p 50051:50051 -p 9464:9464 -v deform-data:/data deformd
# The build stage runs the same install script as the README and CI; the runtime stage installs
# only the shared libraries the binaries load (checked against `readelf -d` of the built binaries
# by scripts/check_docker.py, a test of the default suite, so this list cannot silently rot).
FROM debian:12 AS build
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends sudo ca-certificates >/dev/null
WORKDIR /src
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN ./scripts/install-deps.sh
COPY . .
RUN DEFORM_CMAKE_ARGS="-DDEFORM_BUILD_TESTS=OFF -DDEFORM_BUILD_BENCH=OFF" \
      ./scripts/build.sh deformd deformd-decode deformctl

FROM debian:12
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends \
      libgrpc++1.51 libprotobuf32 libdraco7 libspdlog1.10 libfmt9 libcholmod3 libopenblas0 \
      libprometheus-cpp-core1.0 libseccomp2 libssl3 libtomlplusplus3 libhiredis0.14 >/dev/null \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home-dir /data --shell /usr/sbin/nologin deformd \
 && mkdir -p /data && chown deformd:deformd /data
# deformd runs Draco uploads through its sandboxed decoder, found next to its own binary.
COPY --from=build /src/build/bin/deformd /src/build/bin/deformd-decode /src/build/bin/deformctl /usr/local/bin/
USER deformd
# Session snapshots: sessions survive a restart of the container when /data is a volume.
VOLUME ["/data"]
# 50051: gRPC. 9464: Prometheus /metrics.
EXPOSE 50051 9464
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s --retries=3 \
  CMD ["/usr/local/bin/deformctl", "--server", "127.0.0.1:50051", "health"]
# Inside a container the service must listen on all interfaces to be reachable through -p;
# outside one, deformd's default stays 127.0.0.1. On any address other than loopback, serve
# TLS and require tokens (docker/README.md): append --tls-cert/--tls-key and --tokens.
ENTRYPOINT ["/usr/local/bin/deformd", "--address", "0.0.0.0:50051", \
            "--metrics-address", "0.0.0.0:9464", "--data-dir", "/data"]
