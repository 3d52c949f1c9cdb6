# Renders an animation as a Kubernetes Indexed Job: the pod with completion index I renders
# shard I/8 (frames f with f mod 8 = I), so the 8 completions together write exactly the
# frames of one unsharded run. Keep `completions` and the shard count equal.
#   kubectl apply -f deploy/k8s-indexed-job.yaml
# The image must have `gridrt` on its PATH; scenes and frames live on a shared volume.
apiVersion: batch/v1
kind: Job
metadata:
  name: gridrt-frames
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  # A pod whose frame fails exits non-zero naming the frame; it is retried per index.
  backoffLimitPerIndex: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: gridrt
          image: gridrt:latest
          env:
            - name: SCENE
              value: /data/scenes/shot.toml
          command: ["sh", "-c"]
          args:
            - gridrt render $SCENE --size 1280x720 --out /data/frames/f_####.png --shard ${JOB_COMPLETION_INDEX}/8 --stats /data/stats/shard_${JOB_COMPLETION_INDEX}.jsonl --quiet
          resources:
            limits:
              nvidia.com/gpu: 1
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: gridrt-data
