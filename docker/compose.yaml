# deformd and a Prometheus scraping it:
#   docker compose -f docker/compose.yaml up --build
# gRPC on 127.0.0.1:50051, Prometheus on http://127.0.0.1:9090 (deform_* metrics). The ports
# are published on the host's loopback only: for other hosts, serve TLS with tokens first
# (docker/README.md).
services:
  deformd:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "127.0.0.1:50051:50051"
      - "127.0.0.1:9464:9464"
    volumes:
      - deform-data:/data
    restart: unless-stopped
  prometheus:
    image: prom/prometheus
    volumes:
      - ./prometheus.yml:/etc/prometheus/prometheus.yml:ro
    ports:
      - "127.0.0.1:9090:9090"
    depends_on:
      - deformd
volumes:
  deform-data:
