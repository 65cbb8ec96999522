# Merge the shards written by batch-job.yaml, after it completed:
#   kubectl wait --for=condition=complete --timeout=24h job/avsim-mc && kubectl apply -f deploy/k8s/merge-job.yaml
apiVersion: batch/v1
kind: Job
metadata:
  name: avsim-mc-merge
spec:
  backoffLimit: 0   # a refused merge (missing or overlapping runs) is not fixed by retrying
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.org/avsim:latest   # EDIT: same image as the batch
          command: ["/bin/sh", "-c"]
          args: ["exec avsim merge /results/shard-* --out /results/all"]
          volumeMounts:
            - {name: results, mountPath: /results}
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: avsim-results        # EDIT: the batch's claim
