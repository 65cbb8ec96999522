# An avsim Monte Carlo batch as a Kubernetes Indexed Job: one shard per completion index
# (see docs/cluster.md). Edit the marked values; keep `completions` and `auto/16` equal.
apiVersion: batch/v1
kind: Job
metadata:
  name: avsim-mc
spec:
  completionMode: Indexed
  completions: 16          # EDIT: number of shards (= the N in --shard auto/N below)
  parallelism: 16          # EDIT: shards running at once
  backoffLimitPerIndex: 2  # a failed index is retried and resumes its shard (Kubernetes >= 1.29)
  maxFailedIndexes: 4
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: avsim
          image: registry.example.org/avsim:latest   # EDIT: an image with /usr/local/bin/avsim
          # JOB_COMPLETION_INDEX is set by the Job controller (0-based); avsim reads it for
          # --shard auto/N, and the shell puts it in the output directory name.
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec avsim batch /scenarios/monte_carlo_motors.toml
              --runs 10000
              --shard auto/16
              --threads 2
              --no-plots
              --out /results/shard-$JOB_COMPLETION_INDEX
          resources:
            requests: {cpu: "2", memory: 1Gi}
            limits: {cpu: "2", memory: 2Gi}
          volumeMounts:
            - {name: results, mountPath: /results}
            - {name: scenarios, mountPath: /scenarios, readOnly: true}
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: avsim-results        # EDIT: a ReadWriteMany claim shared by all pods
        - name: scenarios
          configMap:
            name: avsim-scenarios           # kubectl create configmap avsim-scenarios --from-file=scenarios/monte_carlo_motors.toml
