# prserver on SQLite: one replica (a SQLite file has one server; a second
# refuses to start), its database on a volume of its own that outlives the
# pod. The token from the Secret of ../secret.example.yaml (key token).
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: prserver-sqlite
  labels:
    app.kubernetes.io/name: prserver
    app.kubernetes.io/component: sqlite
spec:
  replicas: 1
  serviceName: prserver-sqlite
  selector:
    matchLabels:
      app.kubernetes.io/name: prserver
      app.kubernetes.io/component: sqlite
  template:
    metadata:
      labels:
        app.kubernetes.io/name: prserver
        app.kubernetes.io/component: sqlite
    spec:
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        # The volume is made writable for the image's user.
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: prserver
          image: policy-reuse/prserver:latest
          args:
            - --listen=0.0.0.0:50051
            - --db=/var/lib/prserver/policy-reuse.db
            - --auth_token_file=/etc/prserver/token
            - --workers=2
            - --max_job_memory_bytes=1073741824
            # Every acknowledged write synced: a node's power loss loses none.
            - --durability=full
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
            - name: data
              mountPath: /var/lib/prserver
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
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 10Gi
---
# The StatefulSet's governing (headless) Service, and its gRPC port.
apiVersion: v1
kind: Service
metadata:
  name: prserver-sqlite
  labels:
    app.kubernetes.io/name: prserver
    app.kubernetes.io/component: sqlite
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: prserver
    app.kubernetes.io/component: sqlite
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: kubernetes.io/h2c
