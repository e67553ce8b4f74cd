# ###########################################################################################
# #  A SINGLE-INSTANCE POSTGRESQL FOR TRYING THINGS OUT. IN PRODUCTION USE A MANAGED         #
# #  POSTGRESQL (Cloud SQL, RDS, Azure Database, a CloudNativePG cluster, ...): backups,     #
# #  failover and upgrades are then not yours to build. To switch:                           #
# #    1. remove postgres.yaml from kustomization.yaml (and delete this StatefulSet/PVC);    #
# #    2. set the evojump Secret's database-url to the managed instance, e.g.                #
# #         postgres://evojump:PASSWORD@db.example.internal:5432/evojump                     #
# #       (percent-encode special characters in the password);                              #
# #    3. `kubectl -n evojump rollout restart deploy/evojump-server deploy/evojump-worker`.  #
# #  The evojump processes create their tables themselves (migrations run at start).        #
# ###########################################################################################
#
# The password below must match the one in the evojump Secret's database-url. REPLACE IT.
apiVersion: v1
kind: Secret
metadata:
  name: evojump-postgres
  labels:
    app.kubernetes.io/name: evojump
    app.kubernetes.io/component: postgres
type: Opaque
stringData:
  password: CHANGE-ME
---
# Headless: gives the pod the stable name `postgres` (postgres:5432 in the namespace).
apiVersion: v1
kind: Service
metadata:
  name: postgres
  labels:
    app.kubernetes.io/name: evojump
    app.kubernetes.io/component: postgres
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: evojump
    app.kubernetes.io/component: postgres
  ports:
    - name: postgres
      port: 5432
      targetPort: postgres
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: postgres
  labels:
    app.kubernetes.io/name: evojump
    app.kubernetes.io/component: postgres
spec:
  serviceName: postgres
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: evojump
      app.kubernetes.io/component: postgres
  template:
    metadata:
      labels:
        app.kubernetes.io/name: evojump
        app.kubernetes.io/component: postgres
    spec:
      automountServiceAccountToken: false
      terminationGracePeriodSeconds: 60
      securityContext:
        # The image's postgres user.
        runAsNonRoot: true
        runAsUser: 999
        runAsGroup: 999
        fsGroup: 999
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: postgres
          image: postgres:16
          ports:
            - name: postgres
              containerPort: 5432
          env:
            - name: POSTGRES_USER
              value: evojump
            - name: POSTGRES_DB
              value: evojump
            - name: POSTGRES_PASSWORD
              valueFrom:
                secretKeyRef:
                  name: evojump-postgres
                  key: password
            # A subdirectory: the volume's root holds lost+found, which initdb refuses.
            - name: PGDATA
              value: /var/lib/postgresql/data/pgdata
          readinessProbe:
            exec:
              command: ["pg_isready", "-U", "evojump", "-d", "evojump", "-h", "127.0.0.1"]
            periodSeconds: 5
            timeoutSeconds: 3
          livenessProbe:
            exec:
              command: ["pg_isready", "-U", "evojump", "-d", "evojump", "-h", "127.0.0.1"]
            initialDelaySeconds: 30
            periodSeconds: 20
            timeoutSeconds: 5
            failureThreshold: 6
          resources:
            requests:
              cpu: 250m
              memory: 256Mi
            limits:
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: data
              mountPath: /var/lib/postgresql/data
            - name: run
              mountPath: /var/run/postgresql
      volumes:
        - name: run
          emptyDir: {}
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 10Gi
