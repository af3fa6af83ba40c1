# Prometheus scraping deformd's /metrics (docker/compose.yaml).
global:
  scrape_interval: 5s
scrape_configs:
  - job_name: deformd
    static_configs:
      - targets: ["deformd:9464"]
