# prserver replicas on one PostgreSQL database (--db=postgresql://...), the
# token and the database from the Secret of ../secret.example.yaml. Probes
# are Kubernetes' own gRPC probes (1.24 and later) against prserver's
# grpc.health.v1 service: liveness asks for the server (""), readiness for
# the API, which turns NOT_SERVING as soon as a graceful stop begins.
# The replicas share the database's queue (leases: the README's *Replicas*).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: prserver
  labels:
    app.kubernetes.io/name: prserver
    app.kubernetes.io/component: server
spec:
  replicas: 3
  selector:
    matchLabels:
      app.kubernetes.io/name: prserver
      app.kubernetes.io/component: server
  template:
    metadata:
      labels:
        app.kubernetes.io/name: prserver
        app.kubernetes.io/component: server
    spec:
      # SIGTERM is prserver's graceful stop: calls get
      # --shutdown_grace_seconds, running jobs checkpoint and resume.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: prserver
          image: policy-reuse/prserver:latest
          args:
            - --listen=0.0.0.0:50051
            - --db=$(PRSERVER_DB)
            - --auth_token_file=/etc/prserver/token
            - --workers=2
            # Below the memory limit, so a job that would not fit is refused.
            - --max_job_memory_bytes=1073741824
          env:
            - name: PRSERVER_DB
              valueFrom:
                secretKeyRef:
                  name: prserver
                  key: postgres-uri
            - name: PGPASSWORD
              valueFrom:
                secretKeyRef:
                  name: prserver
                  key: postgres-password
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 2
            failureThreshold: 30
          livenessProbe:
            grpc:
              port: 50051
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          readinessProbe:
            grpc:
              port: 50051
              service: policyreuse.v1.PolicyReuse
            periodSeconds: 5
            timeoutSeconds: 3
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: token
              mountPath: /etc/prserver
              readOnly: true
      volumes:
        - name: token
          secret:
            secretName: prserver
            defaultMode: 0400
            items:
              - key: token
                path: token
