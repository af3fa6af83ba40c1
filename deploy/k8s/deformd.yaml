# deformd replicas: a Deployment (any replica can restore any session from Redis) behind a
# headless Service, which gives the balancer every pod's address instead of one virtual IP.
apiVersion: v1
kind: Service
metadata:
  name: deformd
spec:
  clusterIP: None
  selector: {app: deformd}
  ports: [{name: grpc, port: 50051, appProtocol: grpc}]
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: deformd
spec:
  replicas: 3
  selector:
    matchLabels: {app: deformd}
  strategy:
    # One replica at a time: its sessions move to the others (a pause for their users) before
    # the next one goes.
    rollingUpdate: {maxUnavailable: 1, maxSurge: 1}
  template:
    metadata:
      labels: {app: deformd}
    spec:
      # SIGTERM: health turns NOT_SERVING, calls get --shutdown-grace to finish, the final
      # snapshot goes to Redis and the leases are released; leave time for all of it.
      terminationGracePeriodSeconds: 30
      containers:
        - name: deformd
          image: deformd:latest  # built from docker/Dockerfile
          env:
            - name: POD_NAME
              valueFrom: {fieldRef: {fieldPath: metadata.name}}
            - {name: DEFORMD_ADDRESS, value: "0.0.0.0:50051"}
            - {name: DEFORMD_REDIS, value: "deform-redis:6379"}
            - {name: DEFORMD_REPLICA_ID, value: "$(POD_NAME)"}
            - {name: DEFORMD_SNAPSHOT_INTERVAL_MS, value: "100"}
            - {name: DEFORMD_LOG_FORMAT, value: "json"}
            # Put TLS and tokens here for anything beyond a trusted network (README, "Running
            # it for real"); the balancer then speaks TLS to the pods (grpcs://).
          ports: [{name: grpc, containerPort: 50051}]
          readinessProbe:
            grpc: {port: 50051}
            periodSeconds: 2
            failureThreshold: 1
          livenessProbe:
            grpc: {port: 50051}
            periodSeconds: 10
            failureThreshold: 6
          resources:
            # The sizing rule (deploy/README.md): sessions x vertices x bytes per vertex of the
            # method, plus the upload and factorization headroom.
            requests: {cpu: "2", memory: 8Gi}
            limits: {memory: 8Gi}
