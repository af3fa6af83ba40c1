# Redis for deformd's session snapshots and leases: one instance with append-only persistence
# on a volume, so a Redis restart keeps every session (replicas also rewrite what they hold when
# Redis comes back empty, but a session no replica holds lives only here).
apiVersion: v1
kind: Service
metadata:
  name: deform-redis
spec:
  selector: {app: deform-redis}
  ports: [{name: redis, port: 6379}]
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: deform-redis
spec:
  serviceName: deform-redis
  replicas: 1
  selector:
    matchLabels: {app: deform-redis}
  template:
    metadata:
      labels: {app: deform-redis}
    spec:
      containers:
        - name: redis
          image: redis:7.0
          args: ["--appendonly", "yes", "--appendfsync", "everysec", "--save", ""]
          ports: [{containerPort: 6379}]
          volumeMounts: [{name: data, mountPath: /data}]
          readinessProbe:
            exec: {command: ["redis-cli", "ping"]}
            periodSeconds: 2
  volumeClaimTemplates:
    - metadata: {name: data}
      spec:
        accessModes: [ReadWriteOnce]
        resources: {requests: {storage: 10Gi}}
