# The API servers: stateless (all state is in PostgreSQL), so any number of replicas behind
# the Service; no workers in-process (the worker Deployment runs the trials).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: evojump-server
  labels:
    app.kubernetes.io/name: evojump
    app.kubernetes.io/component: server
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: evojump
      app.kubernetes.io/component: server
  template:
    metadata:
      labels:
        app.kubernetes.io/name: evojump
        app.kubernetes.io/component: server
    spec:
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      # Spread the replicas over nodes so that losing one host leaves the API up.
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: evojump
              app.kubernetes.io/component: server
      terminationGracePeriodSeconds: 30
      containers:
        - name: server
          image: evojump:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["serve", "--workers", "0"]
          ports:
            - name: http
              containerPort: 8080
              protocol: TCP
          env:
            - name: EVOJUMP_BIND
              value: 0.0.0.0:8080
            - name: EVOJUMP_DATABASE
              valueFrom:
                secretKeyRef:
                  name: evojump
                  key: database-url
            - name: EVOJUMP_TOKEN
              valueFrom:
                secretKeyRef:
                  name: evojump
                  key: token
            - name: RUST_LOG
              value: info
          readinessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          # /healthz also checks the database: keep liveness lenient so that a database
          # outage does not restart every server in a loop (readiness takes them out of the
          # Service meanwhile).
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            initialDelaySeconds: 10
            periodSeconds: 20
            timeoutSeconds: 5
            failureThreshold: 6
          resources:
            requests:
              cpu: 100m
              memory: 64Mi
            limits:
              cpu: "1"
              memory: 256Mi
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
---
apiVersion: v1
kind: Service
metadata:
  name: evojump
  labels:
    app.kubernetes.io/name: evojump
    app.kubernetes.io/component: server
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: evojump
    app.kubernetes.io/component: server
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
