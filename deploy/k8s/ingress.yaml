# The balancer: ingress-nginx (it follows the headless Service's endpoints as pods come and go)
# hashing consistently on the session id that clients send as `x-deform-session` metadata,
# speaking gRPC (HTTP/2) to the pods. Calls without the header (CreateSession, ListMethods,
# GetServerInfo) are hashed on an empty key; ingress-nginx then picks any pod.
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: deformd
  annotations:
    nginx.ingress.kubernetes.io/backend-protocol: "GRPC"
    nginx.ingress.kubernetes.io/upstream-hash-by: "$http_x_deform_session"
    # Edit streams live as long as a user edits.
    nginx.ingress.kubernetes.io/proxy-read-timeout: "86400"
    nginx.ingress.kubernetes.io/proxy-send-timeout: "86400"
    nginx.ingress.kubernetes.io/proxy-body-size: "0"
spec:
  ingressClassName: nginx
  tls:
    - hosts: [deform.example.org]
      secretName: deform-tls
  rules:
    - host: deform.example.org
      http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service:
                name: deformd
                port: {name: grpc}
