# w3dc: multi-stage Debian 12 image.  The build stage runs the Makefile's own
# steps (make deps, make, make content); the runtime stage has the server, the
# viewer, the config and the demo content, and no compilers.
FROM debian:12 AS build
WORKDIR /src
COPY . .
RUN apt-get update -qq && apt-get install -y -qq make sudo ca-certificates && \
    make deps && make && make content

FROM debian:12-slim AS runtime
RUN apt-get update -qq && \
    apt-get install -y -qq --no-install-recommends libuv1 libmicrohttpd12 libcjson1 \
        libosmesa6 libassimp5 zlib1g && \
    rm -rf /var/lib/apt/lists/*
WORKDIR /srv/w3dc
COPY --from=build /src/build/release/bin/w3dc-server /src/build/release/bin/w3dc /usr/local/bin/
COPY --from=build /src/www ./www
COPY --from=build /src/config ./config
COPY --from=build /src/content ./content
EXPOSE 8080
CMD ["w3dc-server", "--config", "config/w3dc.json", "--content", "content", "--listen", "0.0.0.0:8080"]
