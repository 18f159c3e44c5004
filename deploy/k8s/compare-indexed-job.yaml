# A ridesim sweep on Kubernetes (docs/cluster.md): an Indexed Job of N shards writing to a
# shared ReadWriteMany volume, and a merge Job that waits for all N shard files and writes the
# report. Apply with `kubectl apply -f compare-indexed-job.yaml`; read the report from the
# volume (work/report/) when job/ridesim-merge is complete:
#   kubectl wait --for=condition=complete job/ridesim-merge --timeout=24h
#
# To change the sweep: RIDESIM_SWEEP (the `ridesim compare` flags, without --out and --shard).
# To change N: `completions` AND RIDESIM_SHARD_COUNT of job/ridesim-compare AND
# RIDESIM_SHARD_COUNT of job/ridesim-merge (three places, the same number).
# The image is built from the repository by deploy/k8s/Dockerfile; push it where the cluster
# pulls from and set `image:` in both Jobs.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: ridesim-work
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 2Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: ridesim-compare
spec:
  completionMode: Indexed
  completions: 16 # N shards; JOB_COMPLETION_INDEX = 0..N-1
  parallelism: 8 # shards running at once
  backoffLimit: 6 # retries over all indices; a retried index replaces its own shard file
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: ridesim:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              mkdir -p /work/shards &&
              exec ridesim --quiet --threads 2 compare $RIDESIM_SWEEP
              --shard auto --force
              --out /work/shards/shard-$JOB_COMPLETION_INDEX-of-$RIDESIM_SHARD_COUNT.json
          env:
            - name: RIDESIM_SHARD_COUNT # Kubernetes gives the index, not the count
              value: "16"
            - name: RIDESIM_SWEEP
              value: "--seeds 1,2,3"
          resources:
            requests: {cpu: "2", memory: 1Gi}
            limits: {memory: 1Gi}
          volumeMounts:
            - {name: work, mountPath: /work}
      volumes:
        - name: work
          persistentVolumeClaim: {claimName: ridesim-work}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: ridesim-merge
spec:
  backoffLimit: 2
  activeDeadlineSeconds: 86400 # gives up if the shards never all arrive
  template:
    spec:
      restartPolicy: Never
      initContainers:
        # Waits until every shard file is there (shards are written atomically: a file that
        # exists is whole).
        - name: wait-for-shards
          image: ridesim:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              until [ "$(ls /work/shards/shard-*-of-$RIDESIM_SHARD_COUNT.json 2>/dev/null | wc -l)"
              -ge "$RIDESIM_SHARD_COUNT" ]; do sleep 10; done
          env:
            - {name: RIDESIM_SHARD_COUNT, value: "16"}
          volumeMounts:
            - {name: work, mountPath: /work}
      containers:
        - name: merge
          image: ridesim:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec ridesim --quiet compare merge
              /work/shards/shard-*-of-$RIDESIM_SHARD_COUNT.json --out /work/report
          env:
            - {name: RIDESIM_SHARD_COUNT, value: "16"}
          resources:
            requests: {cpu: "1", memory: 2Gi}
            limits: {memory: 2Gi}
          volumeMounts:
            - {name: work, mountPath: /work}
      volumes:
        - name: work
          persistentVolumeClaim: {claimName: ridesim-work}
