# The workers: each pod leases one trial at a time from PostgreSQL and runs it with 2
# simulation threads. Scale with `kubectl -n evojump scale deploy/evojump-worker --replicas N`.
#
# On SIGTERM (rollout, drain, scale-down) a worker stops claiming, finishes the generation in
# flight, releases its lease and exits 0; terminationGracePeriodSeconds leaves it the time.
# A pod that dies without that (node lost, OOM kill) holds its lease until it expires
# (EVOJUMP_LEASE); then another worker resumes the trial from its last checkpoint, with a
# result bit-identical to an uninterrupted run.
#
# No probes: a worker serves no HTTP. It exits non-zero when its database work fails, and
# the kubelet restarts it.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: evojump-worker
  labels:
    app.kubernetes.io/name: evojump
    app.kubernetes.io/component: worker
spec:
  replicas: 4
  selector:
    matchLabels:
      app.kubernetes.io/name: evojump
      app.kubernetes.io/component: worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: evojump
        app.kubernetes.io/component: worker
    spec:
      automountServiceAccountToken: false
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: worker
          image: evojump:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["worker", "--workers", "1", "--threads", "2"]
          env:
            - name: EVOJUMP_DATABASE
              valueFrom:
                secretKeyRef:
                  name: evojump
                  key: database-url
            - name: EVOJUMP_LEASE
              value: 30s
            - name: RUST_LOG
              value: info
          resources:
            requests:
              cpu: "2"
              memory: 256Mi
            limits:
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi
