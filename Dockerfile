# w3dc: multi-stage Debian 12 image.  Every step is tools/docker-steps.sh's,
# which tests/docker/run.sh runs outside a container: the build stage has
# compilers, -dev libraries and what fetches the demo models (no chromium,
# nginx, wrk or draco); the runtime stage has the two programs, the viewer,
# the configuration and the demo content, and only the shared libraries the
# programs link.
FROM debian:12 AS build
WORKDIR /src
COPY . .
RUN tools/docker-steps.sh deps build && \
    tools/docker-steps.sh build && \
    tools/docker-steps.sh install /stage

FROM debian:12-slim AS runtime
COPY tools/docker-steps.sh /tmp/docker-steps.sh
RUN /tmp/docker-steps.sh deps runtime && rm /tmp/docker-steps.sh
COPY --from=build /stage/ /
WORKDIR /srv/w3dc
EXPOSE 8080
CMD ["w3dc-server", "--config", "config/w3dc.json", "--content", "content", "--listen", "0.0.0.0:8080"]
