# One frame of an animation per pod: an Indexed Job, whose pod N gets JOB_COMPLETION_INDEX=N
# and renders frame N. Frames are written atomically to a shared volume and existing ones are
# skipped (--skip-existing), so a pod that is retried, or the Job deleted and applied again,
# renders only the frames that are missing.
#
#   docker build -f deploy/k8s/Dockerfile -t specula .        # push it where the nodes pull
#   kubectl create configmap specula-scenes --from-file=scene.toml
#   kubectl apply -f deploy/k8s/frames-job.yaml
#   kubectl wait --for=condition=complete --timeout=1h job/specula-frames
#
# Set `completions` to the scene's frame count. The claim `specula-frames` must be a
# ReadWriteMany volume (NFS, CephFS, ...) when pods run on several nodes.
# Not run here: this repository's CI has no Kubernetes cluster (the Slurm recipe is tested).
apiVersion: batch/v1
kind: Job
metadata:
  name: specula-frames
spec:
  completionMode: Indexed
  completions: 120
  parallelism: 8
  backoffLimit: 6
  template:
    spec:
      restartPolicy: Never
      securityContext:
        fsGroup: 65532
      containers:
        - name: render
          image: specula:latest
          # Kubernetes replaces $(JOB_COMPLETION_INDEX) with the pod's index.
          args:
            - render
            - /scenes/scene.toml
            - --frame
            - $(JOB_COMPLETION_INDEX)
            - -o
            - /frames/frame_####.png
            - --skip-existing
            - --threads
            - "2"
            - --quiet
          resources:
            requests:
              cpu: "2"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 2Gi
          volumeMounts:
            - name: scenes
              mountPath: /scenes
              readOnly: true
            - name: frames
              mountPath: /frames
      volumes:
        - name: scenes
          configMap:
            name: specula-scenes
        - name: frames
          persistentVolumeClaim:
            claimName: specula-frames
