# REPLACE BOTH VALUES before applying, and keep the real ones out of git: evojump refuses to
# start while either is a placeholder (a token must also be at least 16 bytes), so a deploy
# with this file as committed fails loudly, naming the setting. Alternatively drop
# this file from kustomization.yaml and create the Secret by hand:
#
#   kubectl -n evojump create secret generic evojump \
#     --from-literal=database-url='postgres://evojump:PASSWORD@HOST:5432/evojump' \
#     --from-literal=token="$(openssl rand -hex 32)"
#
# database-url: the PostgreSQL every server and worker shares. With the in-cluster
#   postgres.yaml it is postgres://evojump:<the password in the evojump-postgres
#   Secret>@postgres:5432/evojump; with a managed PostgreSQL, its host, user and password.
# token: the bearer token that POST requests must send (Authorization: Bearer <token>).
apiVersion: v1
kind: Secret
metadata:
  name: evojump
  labels:
    app.kubernetes.io/name: evojump
type: Opaque
stringData:
  database-url: postgres://evojump:CHANGE-ME@postgres:5432/evojump
  token: CHANGE-ME
