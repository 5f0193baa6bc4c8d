# A Ray cluster for rl-tp studies, for Ray's cluster launcher (docs/cluster.md walks through it):
#
#   ray up cluster/example.yaml            # from the checkout: file_mounts copies it to every node
#   ray dashboard cluster/example.yaml     # forwards the dashboard to http://127.0.0.1:8265
#   RAY_AUTH_TOKEN=$(ray exec cluster/example.yaml 'ray get-auth-token' | tail -1) \
#     ray job submit --address http://127.0.0.1:8265 --working-dir . -- \
#     rl-tp tune tune_configs/atari.yaml --storage-path s3://YOUR-BUCKET/studies
#   ray down cluster/example.yaml
#
# Every node installs the same rl-tp (and Ray 2.61) from the copy of this checkout, so the
# trial actors and EnvRunners that Ray places on any node can import it. Storage must be
# reachable from every node: an S3 bucket (the nodes' IAM role needs read/write on it) or a
# shared filesystem mounted at the same path everywhere. Adapt the region, the AMI and the
# instance types; the CPU counts of the tune_configs/ headers tell you what one trial needs.
cluster_name: rl-tp

max_workers: 8
idle_timeout_minutes: 10
upscaling_speed: 1.0

provider:
  type: aws
  region: us-west-2
  cache_stopped_nodes: false

auth:
  ssh_user: ubuntu

available_node_types:
  head:
    resources: {}
    node_config:
      InstanceType: m5.2xlarge
      ImageId: ami-0dd6adfad4ad37eec   # Ubuntu 22.04 (us-west-2); any image with Python 3.10-3.12
      BlockDeviceMappings:
        - DeviceName: /dev/sda1
          Ebs: {VolumeSize: 100}
  cpu_worker:                          # EnvRunners and CPU learners (A3C, the default studies)
    min_workers: 0
    max_workers: 6
    resources: {}
    node_config:
      InstanceType: c5.9xlarge         # 36 vCPUs: four 9-CPU Atari trials
      ImageId: ami-0dd6adfad4ad37eec
  gpu_worker:                          # IMPALA/APPO/PPO learners with resources.gpus_per_learner: 1
    min_workers: 0
    max_workers: 2
    resources: {}
    node_config:
      InstanceType: g5.2xlarge
      ImageId: ami-0dd6adfad4ad37eec   # use a Deep Learning AMI (NVIDIA driver) for real GPU runs

head_node_type: head

file_mounts:
  "~/rl-tp": "."                        # this checkout, relative to where `ray up` runs

rsync_exclude:
  - "**/.git"
  - "**/.venv"
  - "**/results"
  - "**/__pycache__"

setup_commands:
  - sudo apt-get update -y && sudo apt-get install -y python3-venv swig
  - test -d ~/venv || python3 -m venv ~/venv
  - ~/venv/bin/pip install --quiet --upgrade pip
  # The CPU build of torch on CPU nodes; on GPU nodes pip's default torch wheel (with CUDA).
  - ~/venv/bin/pip install --quiet 'torch>=2.2,<2.14'
  - ~/venv/bin/pip install --quiet -e '~/rl-tp[atari,pommerman,minatar,box2d]'
  - grep -q 'venv/bin' ~/.bashrc || echo 'export PATH=$HOME/venv/bin:$PATH' >> ~/.bashrc

head_start_ray_commands:
  - ~/venv/bin/ray stop
  - ulimit -n 65536; ~/venv/bin/ray start --head --port=6379 --dashboard-host=127.0.0.1 --autoscaling-config=~/ray_bootstrap_config.yaml

worker_start_ray_commands:
  - ~/venv/bin/ray stop
  - ulimit -n 65536; ~/venv/bin/ray start --address=$RAY_HEAD_IP:6379
