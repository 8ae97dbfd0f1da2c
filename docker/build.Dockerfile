# The build stage: membrane's two programs compiled from this tree, as in the release preset
# (warnings are errors), without tests or benchmarks, installed into /opt/membrane. The run image
# (docker/Dockerfile) copies that prefix and nothing else. Context: the repository's root.
#   DOCKER_BUILDKIT=0 docker build --network host -f docker/build.Dockerfile -t membrane-build .
FROM membrane-base:bookworm
# What membrane-peer and membrane-coordinator compile against (.ci/deps has them among the rest).
RUN apt-get update -q \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
      cmake ninja-build g++ pkg-config \
      libeigen3-dev libassimp-dev zlib1g-dev nlohmann-json3-dev libcli11-dev libboost-dev \
      libosmesa6-dev libturbojpeg0-dev libsuitesparse-dev libopenblas0-serial \
      libsqlite3-dev libsodium-dev libzstd-dev \
 && rm -rf /var/lib/apt/lists/*
COPY . /src
RUN cmake -S /src -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DMEMBRANE_WARNINGS_AS_ERRORS=ON \
      -DMEMBRANE_BUILD_TESTS=OFF -DMEMBRANE_WITH_BENCH=OFF \
 && cmake --build /build --target membrane-peer membrane-coordinator \
 && cmake --install /build --prefix /opt/membrane \
 && rm -rf /build
