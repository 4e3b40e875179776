# A sharded ecoswarm sweep as a Kubernetes Indexed Job: pod K of N flies shard K/N (shards are
# numbered from 0, as JOB_COMPLETION_INDEX is) into /runs/shard-K on a shared volume; once the
# Job has completed, merge with a second run of the image (see README.md here).
# Not exercised by this repository's CI (no cluster here); deploy/slurm/test-local is.
apiVersion: batch/v1
kind: Job
metadata:
  name: ecoswarm-sweep
spec:
  completionMode: Indexed
  completions: 4          # N: the number of shards
  parallelism: 4
  backoffLimit: 8         # a failed pod reruns its shard, which resumes where it stopped
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: ecoswarm:latest   # an image with the ecoswarm binary on PATH (cargo install --path .)
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec ecoswarm sweep "$SWEEP" --shard "$JOB_COMPLETION_INDEX/$SHARDS"
              --jobs "$CPUS" --out "/runs/shard-$JOB_COMPLETION_INDEX" --quiet
          env:
            - name: SWEEP
              value: scenarios/sweeps/loss_policy.ron   # bundled sweeps are built into the binary
            - name: SHARDS
              value: "4"                                # keep equal to completions
            - name: CPUS
              valueFrom:
                resourceFieldRef: { resource: limits.cpu, divisor: "1" }
          resources:
            requests: { cpu: "1", memory: 1Gi }
            limits: { cpu: "1", memory: 2Gi }
          volumeMounts:
            - { name: runs, mountPath: /runs }
      volumes:
        - name: runs
          persistentVolumeClaim:
            claimName: ecoswarm-runs   # ReadWriteMany, shared by every pod and the merge
