# The replicas' gRPC port. gRPC keeps one HTTP/2 connection open, so a
# ClusterIP balances connections, not calls: clients that should spread
# over the replicas open several channels, or use the headless form
# (clusterIP: None) with a round_robin client.
apiVersion: v1
kind: Service
metadata:
  name: prserver
  labels:
    app.kubernetes.io/name: prserver
    app.kubernetes.io/component: server
spec:
  selector:
    app.kubernetes.io/name: prserver
    app.kubernetes.io/component: server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: kubernetes.io/h2c
