# kubectl apply -k deploy/k8s
#
# Set the image to the one you pushed (docker build -f deploy/Dockerfile -t REGISTRY/evojump:TAG .):
#   cd deploy/k8s && kustomize edit set image evojump=REGISTRY/evojump:TAG
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: evojump
resources:
  - namespace.yaml
  - secret.yaml
  # In-cluster PostgreSQL for trials; remove for a managed one (see postgres.yaml).
  - postgres.yaml
  - server.yaml
  - worker.yaml
images:
  - name: evojump
    newName: registry.example.com/evojump
    newTag: "0.1.0"
