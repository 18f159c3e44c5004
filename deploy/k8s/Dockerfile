# The image the Kubernetes Jobs of compare-indexed-job.yaml run: the ridesim binary on a slim
# Debian. Build from the repository root:
#   docker build -f deploy/k8s/Dockerfile -t REGISTRY/ridesim:VERSION .
FROM rust:1.89-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked --bin ridesim

FROM debian:bookworm-slim
COPY --from=build /src/target/release/ridesim /usr/local/bin/ridesim
USER 65534:65534
ENTRYPOINT []
CMD ["ridesim", "--help"]
