apiVersion: v1
kind: Namespace
metadata:
  name: evojump
  labels:
    app.kubernetes.io/name: evojump
