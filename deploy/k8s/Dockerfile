# The specula image for deploy/k8s/frames-job.yaml. Build at the repository's root:
#
#   docker build -f deploy/k8s/Dockerfile -t specula .
#
# The build targets x86-64-v3 (AVX2 and FMA, .cargo/config.toml): nodes need a CPU from 2013
# or later. For older nodes, build with --build-arg RUSTFLAGS="-C target-cpu=x86-64".
FROM rust:1.89-bookworm AS build
ARG RUSTFLAGS=
ENV RUSTFLAGS=${RUSTFLAGS}
WORKDIR /src
COPY . .
RUN cargo build --release --locked --bin specula

FROM debian:bookworm-slim
COPY --from=build /src/target/release/specula /usr/local/bin/specula
# Unprivileged; the Job's volumes must be writable by this user (fsGroup in the manifest).
USER 65532:65532
ENTRYPOINT ["specula"]
