# The run image: membrane-peer and membrane-coordinator with only their run-time libraries,
# running as the unprivileged user membrane. PROGRAMS is the image whose /opt/membrane it copies:
# membrane-build (docker/build.Dockerfile, compiled in a container) by default, or one that holds
# a prefix installed from a build on this machine (docker/test.sh --prebuilt: CI reuses the tree
# it compiled already). Context: anything (nothing is copied from it).
#   DOCKER_BUILDKIT=0 docker build --network host -f docker/Dockerfile -t membrane docker/
ARG PROGRAMS=membrane-build
FROM ${PROGRAMS} AS programs

FROM membrane-base:bookworm
# The shared libraries the two programs need (ldd), by package: assimp (mesh files), OSMesa
# (frames; it brings LLVM's llvmpipe), libjpeg-turbo, CHOLMOD with single-threaded OpenBLAS (the
# implicit integrators; Debian's CHOLMOD links METIS for its orderings), SQLite, libsodium, zstd.
RUN apt-get update -q \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
      libassimp5 libosmesa6 libturbojpeg0 libcholmod3 libopenblas0-serial libsqlite3-0 libsodium23 libzstd1 zlib1g \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin \
 && useradd --system --uid 10001 --user-group --home-dir /var/lib/membrane --create-home --shell /usr/sbin/nologin membrane \
 && mkdir -p /var/lib/membrane/state && chown membrane:membrane /var/lib/membrane/state
COPY --from=programs /opt/membrane /opt/membrane
ENV PATH=/opt/membrane/bin:$PATH OPENBLAS_NUM_THREADS=1
USER membrane
WORKDIR /var/lib/membrane
# The coordinator's state (coordinator.sqlite, geometry.sqlite): a volume, kept across restarts.
VOLUME /var/lib/membrane/state
CMD ["membrane-coordinator", "--help"]
