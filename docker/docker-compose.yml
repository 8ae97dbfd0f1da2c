# The whole system in containers: a coordinator, two actor peers and a viewer that renders for
# observers, each on host networking and bound to a loopback address of its own (the daemon has
# no bridge, and nothing listens beyond loopback). docker/demo.sh and docker/test.sh drive it:
# they bring the coordinator up, create a session through REST, then start the peers with its id
# and owner token (a peer that joins a sphere scene's fresh session makes and uploads its geometry).
#
#   MEMBRANE_NET      the first three parts of the loopback addresses (default 127.77.0):
#                     coordinator .2, actor-a .3, actor-b .4, viewer .5
#   MEMBRANE_PORT     the coordinator's port (default 8080)
#   MEMBRANE_SESSION  the session the peers join, and MEMBRANE_TOKEN its owner token (unset, a
#                     peer stops at once: "--session: is empty")
#   MEMBRANE_IMAGE    the run image (default membrane:latest)
version: "3.7"

x-peer: &peer
  image: ${MEMBRANE_IMAGE:-membrane:latest}
  network_mode: host
  init: true
  stop_signal: SIGINT  # a peer leaves its session and prints its JSON summary
  stop_grace_period: 10s

services:
  coordinator:
    image: ${MEMBRANE_IMAGE:-membrane:latest}
    network_mode: host
    init: true
    stop_signal: SIGINT
    command:
      - membrane-coordinator
      - --listen=${MEMBRANE_NET:-127.77.0}.2:${MEMBRANE_PORT:-8080}
      - --data=/var/lib/membrane/state
      - --webui=/opt/membrane/share/membrane/webui
    volumes:
      - state:/var/lib/membrane/state

  actor-a:
    <<: *peer
    command:
      - membrane-peer
      - join
      - --coordinator=http://${MEMBRANE_NET:-127.77.0}.2:${MEMBRANE_PORT:-8080}
      - --session
      - ${MEMBRANE_SESSION:-}
      - --token
      - ${MEMBRANE_TOKEN:-}
      - --udp=${MEMBRANE_NET:-127.77.0}.3:0
      - --poke=2080,1.0,0.5,0.5

  actor-b:
    <<: *peer
    command:
      - membrane-peer
      - join
      - --coordinator=http://${MEMBRANE_NET:-127.77.0}.2:${MEMBRANE_PORT:-8080}
      - --session
      - ${MEMBRANE_SESSION:-}
      - --token
      - ${MEMBRANE_TOKEN:-}
      - --udp=${MEMBRANE_NET:-127.77.0}.4:0
      - --poke=11000,-0.8,0.4,0.5

  viewer:
    <<: *peer
    command:
      - membrane-peer
      - join
      - --coordinator=http://${MEMBRANE_NET:-127.77.0}.2:${MEMBRANE_PORT:-8080}
      - --session
      - ${MEMBRANE_SESSION:-}
      - --token
      - ${MEMBRANE_TOKEN:-}
      - --udp=${MEMBRANE_NET:-127.77.0}.5:0
      - --role=viewer

volumes:
  state:
