# The cdcr services in one container image (docs/deployment.md, "Containers").
#
#   docker build -t cdcr:latest .            # or: docker-compose build
#   docker run --rm cdcr:latest cdcr-plant --help
#
# Stage "build": Debian 12 and the project's own tools/setup.sh (the packages and the build of the
# README's quick start, so the image is built exactly as a workstation is), then cmake --install
# into a staging root. Stage "run": Debian 12 with only the runtime libraries, the executables and
# the deploy/ files, as a non-root user. docker-compose.yml runs one container per process from it.

ARG DEBIAN_IMAGE=debian:bookworm

FROM ${DEBIAN_IMAGE} AS build
WORKDIR /src
COPY . /src
# As root setup.sh calls apt-get itself (no sudo in the image). It builds the default tree in build/
# (CMAKE_INSTALL_PREFIX /usr/local: the services' compiled-in fallback QoS path points there).
RUN ./tools/setup.sh

# What the run image ships: the service processes, the launcher, and cdcr-sim (reads a recording).
ARG CDCR_EXECUTABLES="cdcr-plant cdcr-motor-bridge cdcr-imu-estimator cdcr-controller cdcr-supervisor cdcr-recorder cdcr-launch cdcr-sim"
# The install step (top-level CMakeLists.txt): executables to /usr/local/bin, deploy/'s contents to
# /usr/local/share/cdcr/ (qos/cdcr_qos.xml there is the services' fallback QoS file). Then only
# CDCR_EXECUTABLES stay (cdcr-bench would need libbenchmark); the install's share/cdcr/deploy -> .
# lets the launch files' and docker-compose.yml's source-tree paths (--config deploy/launch/...)
# resolve from the working directory /usr/local/share/cdcr.
RUN set -eu; \
    stage=/stage; prefix=/usr/local; share="$stage$prefix/share/cdcr"; \
    DESTDIR="$stage" cmake --install build --prefix "$prefix"; \
    for file in "$stage$prefix"/bin/*; do \
      case " $CDCR_EXECUTABLES " in *" ${file##*/} "*) ;; *) rm -f "$file" ;; esac; \
    done; \
    for exe in $CDCR_EXECUTABLES; do \
      [ -x "$stage$prefix/bin/$exe" ] || { echo "Dockerfile: cmake --install did not install '$exe'" >&2; exit 1; }; \
    done; \
    [ -f "$share/qos/cdcr_qos.xml" ] || { echo "Dockerfile: no $share/qos/cdcr_qos.xml installed" >&2; exit 1; }; \
    [ -L "$share/deploy" ] || { echo "Dockerfile: cmake --install made no $share/deploy link" >&2; exit 1; }; \
    strip --strip-unneeded "$stage$prefix"/bin/cdcr-*

FROM ${DEBIAN_IMAGE} AS run
# The shared libraries the executables link (ldd build/bin/cdcr-*, dpkg -S on each, Debian 12 names);
# their own dependencies (foonathan-memory, tinyxml2, OpenSSL, SQLite) come with libfastrtps2.9, and
# libc6, libstdc++6, libgcc-s1 are in the base image. tests/deploy checks this list against ldd.
RUN apt-get update -qq \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      libfastrtps2.9 libfastcdr1 libspdlog1.10 libfmt9 libyaml-cpp0.7 \
 && rm -rf /var/lib/apt/lists/*
COPY --from=build /stage/usr/local/ /usr/local/
# Fails the image build when an executable needs a library the packages above did not bring.
RUN ! ldd /usr/local/bin/cdcr-* | grep "not found"
# Non-root. /var/lib/cdcr/logs is where the compose file mounts the recording directory.
RUN groupadd --system --gid 10001 cdcr \
 && useradd --system --uid 10001 --gid cdcr --home-dir /var/lib/cdcr --create-home --shell /usr/sbin/nologin cdcr \
 && install -d -o cdcr -g cdcr /var/lib/cdcr/logs
USER cdcr:cdcr
# Relative --config paths (deploy/launch/...) resolve here (through the deploy -> . link), as in the
# source tree.
WORKDIR /usr/local/share/cdcr
ENV FASTRTPS_DEFAULT_PROFILES_FILE=/usr/local/share/cdcr/qos/cdcr_qos.xml
CMD ["cdcr-supervisor", "--help"]
