# The membrane coordinator's REST and WebSocket API, version 1: the contract that
# server/api implements and tests/integration/check_coordinator_api.py checks every response
# against. Schemas are JSON Schema 2020-12 (OpenAPI 3.1). components/schemas/Scene, Level and
# Poke copy scenes/scene.schema.json; the API test fails when the two drift apart.
openapi: 3.1.0
info:
  title: membrane coordinator
  version: 1.0.0
  summary: Sessions, peers, partitions, pokes, events and frames of shared deformable surfaces.
  description: |
    The control plane of membrane (DESIGN.md, "Parts"): it keeps sessions (a scene and its
    geometry), the peers that join them, the partition of the surface's tiles among the
    actors, and a per-session event log. It never simulates, nor renders: it relays the
    frames a rendering peer draws to the browsers that observe the session.

    **Encoding.** Every body is JSON (`application/json`, UTF-8; a request body with a content
    type that is not JSON is 415) except the geometry
    (`application/octet-stream`, a `.mgrid` file), `/metrics` (Prometheus text) and this
    document (YAML). Times are RFC 3339 UTC strings with milliseconds
    (`2026-12-13T17:40:00.123Z`). Session ids are 16 lowercase hex characters; peer ids are
    integers from 1, counted per session. Request objects reject unknown fields.

    **Authentication.** Writes need a bearer token, `Authorization: Bearer <token>` (64
    lowercase hex characters); the WebSocket routes also take `?token=<token>`. Creating a
    session returns its owner token; joining a peer returns that peer's token. Every GET route
    is open to observers without a token. A write without a token is 401 `unauthorized`; a
    token that is not one the route accepts is 403 `forbidden`. A request with a token for a
    session or peer that does not exist is 404 `not_found`.

    **Errors.** Every 4xx and 5xx response has the body
    `{"error": {"status", "code", "message", "field"?}}` (schema Error). `field` names the
    request field at fault when there is one: a dotted path into the body
    (`scene.material.tension`, `scene.pokes[0].face`, `role`), a query parameter (`after`) or
    `body` for the body as a whole (a geometry file the decoder rejects). Codes:
    `invalid_json` (400, the body is not JSON), `invalid_field` (400), `invalid_target` (400 on
    any route: a request target with bad escapes, empty, `.` or `..` segments), `unauthorized` (401),
    `forbidden` (403), `not_found` (404: also every path under /api that this document does
    not describe), `method_not_allowed` (405, with an `Allow` header listing the methods this
    document gives the path), `conflict` (409), `limit_reached` (409: one of the coordinator's
    limits, below, named in the message), `payload_too_large` (413),
    `unsupported_media_type` (415: a JSON body sent as another content type, geometry sent as
    anything but application/octet-stream), `upgrade_required` (426: a WebSocket-only route
    without an upgrade), `internal` (500).

    **Limits.** Each is membrane-coordinator's flag (the defaults here), each is reached with
    an error naming it, and each refusal is counted in `/metrics` as
    `membrane_limit_refusals_total{limit}`. JSON bodies at most 1 MiB (1048576 bytes,
    `--max-body`), geometry at most 64 MiB (`--max-geometry`, which can only lower it), request
    headers at most 8 KiB: each over its limit 413 `payload_too_large`. Scene levels (geometry,
    physics, network, render) at most 10 (`--max-level`; 400 `invalid_field` naming the level).
    At most 64 peers per session (`--max-peers`), 10000 sessions (`--max-sessions`) and 256
    observers (event and frame streams) per session (`--max-observers`, refused at the
    upgrade): 409 `limit_reached` beyond. Heartbeat stats at most 32 entries. A frame message
    at most 4 MiB (4194304 bytes), its metadata at most 4 KiB; other WebSocket messages from
    clients are at most 64 KiB (a larger one closes the connection with 1009, counted as
    `message`). A slow WebSocket client has at most 256 messages queued (`--event-queue`; the
    oldest go first and it is told how many) and one frame (the newest wins).

    **Idle sessions.** A session without peers that has logged no event for a day
    (`--session-idle`, in seconds; 0: never) is deleted: its observers get
    `{"type": "session_expired"}` before their streams close, and
    `membrane_sessions_expired_total` counts it. Nothing else is ever deleted without a
    request.

    **Liveness.** A peer silent (no heartbeat, no control message) for longer than its
    session's `heartbeat_timeout_s` is dropped (event `peer_timed_out`); closing a peer's
    control WebSocket drops it at once (event `peer_left`, reason `disconnected`). Every join
    or drop of an actor re-plans the partition (event `partition_changed`).

    **Persistence.** Everything acknowledged is on disk (SQLite under `--data`) before the
    response leaves, but for heartbeats: a peer's `last_seen_at` and stats are written every
    100 ms, so a crash loses at most that much of them (a graceful stop loses nothing). A
    restarted coordinator has the same sessions, peers, geometry, partitions and event log; restored peers are disconnected and get one heartbeat timeout
    to come back.
  license:
    name: see the repository
servers:
  - url: http://127.0.0.1:8080
    description: membrane-coordinator --listen 127.0.0.1:8080
security: []
tags:
  - name: service
  - name: sessions
  - name: peers
  - name: partition
  - name: events
  - name: frames

paths:
  /healthz:
    get:
      tags: [service]
      operationId: getHealth
      summary: Liveness and counts.
      responses:
        '200':
          description: The coordinator is up.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Health'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '500': {$ref: '#/components/responses/Internal'}

  /metrics:
    get:
      tags: [service]
      operationId: getMetrics
      summary: Prometheus metrics (text exposition format 0.0.4).
      description: |
        Gauges `membrane_sessions`, `membrane_peers`, `membrane_websocket_clients`; counters
        `membrane_http_requests_total{route,method,status}` (route is the path template, e.g.
        `/api/v1/sessions/{id}`), `membrane_events_total`, `membrane_events_dropped_total`,
        `membrane_relayed_bytes_total`; for frames, the counters `membrane_frames_relayed_total`
        (frames written to observers) and `membrane_frames_dropped_total` (frames replaced by a
        newer one before a slow observer took them) and the gauge `membrane_frame_views`
        (distinct views observers watch).
      responses:
        '200':
          description: The metrics.
          content:
            text/plain; version=0.0.4:
              schema: {type: string}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '500': {$ref: '#/components/responses/Internal'}

  /api/v1/openapi.yaml:
    get:
      tags: [service]
      operationId: getOpenApi
      summary: This document.
      responses:
        '200':
          description: The OpenAPI document, byte for byte server/api/openapi.yaml.
          content:
            application/yaml:
              schema: {type: string}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '500': {$ref: '#/components/responses/Internal'}

  /api/v1/sessions:
    post:
      tags: [sessions]
      operationId: createSession
      summary: Create a session from a scene.
      description: |
        Anyone may create a session; the response holds its owner token, the only way to
        delete it, upload its geometry or join peers. The scene is checked as membrane-peer
        checks a scene file (scenes/scene.schema.json and the checks C++ adds); a fault is 400
        `invalid_field` with `field` = `scene.` and the scene's field path. The log starts with
        `session_created`.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/CreateSessionRequest'}
      responses:
        '201':
          description: Created.
          headers:
            Location:
              description: /api/v1/sessions/{id}
              schema: {type: string, pattern: '^/api/v1/sessions/[0-9a-f]{16}$'}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/CreateSessionResponse'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '500': {$ref: '#/components/responses/Internal'}
    get:
      tags: [sessions]
      operationId: listSessions
      summary: Every session, oldest first.
      responses:
        '200':
          description: The sessions.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/SessionList'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '500': {$ref: '#/components/responses/Internal'}

  /api/v1/sessions/{id}:
    parameters:
      - $ref: '#/components/parameters/SessionIdParam'
    get:
      tags: [sessions]
      operationId: getSession
      summary: One session with its scene and peers (a private one's needs a token).
      security:  # none, or (a private session's) a token
        - {}
        - bearer: []
      responses:
        '200':
          description: The session.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Session'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '500': {$ref: '#/components/responses/Internal'}
    delete:
      tags: [sessions]
      operationId: deleteSession
      summary: Delete a session, its peers, geometry and log (owner token).
      description: |
        Event WebSockets of the session receive `session_deleted` and are closed; peers'
        control WebSockets, the frame upload and the observers' frame WebSockets are closed.
      security:
        - bearer: []
      responses:
        '204': {description: Deleted.}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '500': {$ref: '#/components/responses/Internal'}

  /api/v1/sessions/{id}/geometry:
    parameters:
      - $ref: '#/components/parameters/SessionIdParam'
    put:
      tags: [sessions]
      operationId: putGeometry
      summary: Upload (or replace) the session's .mgrid geometry (owner token).
      description: |
        The body is a `.mgrid` file (protocol/include/membrane/protocol/mgrid.hpp) whose level
        is the scene's `geometry.level`. A file the decoder rejects, or one of another level,
        is 400 `invalid_field` with `field` = `body` and the decoder's message. A content type
        other than `application/octet-stream` is 415. Logs `geometry_uploaded`.
      security:
        - bearer: []
      requestBody:
        required: true
        content:
          application/octet-stream:
            schema: {type: string, contentEncoding: binary, maxLength: 67108864}
      responses:
        '204': {description: Stored.}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '500': {$ref: '#/components/responses/Internal'}
    get:
      tags: [sessions]
      operationId: getGeometry
      summary: The geometry as uploaded, byte for byte (a private session's needs a token).
      security:  # none, or (a private session's) a token
        - {}
        - bearer: []
      responses:
        '200':
          description: The .mgrid file.
          content:
            application/octet-stream:
              schema: {type: string, contentEncoding: binary}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404':
          description: No such session, or no geometry uploaded yet.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '500': {$ref: '#/components/responses/Internal'}

  /api/v1/sessions/{id}/peers:
    parameters:
      - $ref: '#/components/parameters/SessionIdParam'
    post:
      tags: [peers]
      operationId: joinPeer
      summary: Join a peer (owner token).
      description: |
        The response holds the new peer's token, the session key peers authenticate UDP
        packets with, the other peers and the partition (re-planned when the peer is an
        actor). `point_of_interest` is for actors only (400 on a viewer). Logs `peer_joined`,
        and `partition_changed` for an actor. 409 `limit_reached` when the session has its most
        peers (64 by default, `--max-peers`), 409 `conflict` when another peer of the session
        has the same endpoint (field `endpoint`).
      security:
        - bearer: []
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/JoinPeerRequest'}
      responses:
        '201':
          description: Joined.
          headers:
            Location:
              description: /api/v1/sessions/{id}/peers/{peer}
              schema: {type: string, pattern: '^/api/v1/sessions/[0-9a-f]{16}/peers/[1-9][0-9]*$'}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/JoinPeerResponse'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '500': {$ref: '#/components/responses/Internal'}

  /api/v1/sessions/{id}/peers/{peer}:
    parameters:
      - $ref: '#/components/parameters/SessionIdParam'
      - $ref: '#/components/parameters/PeerIdParam'
    delete:
      tags: [peers]
      operationId: leavePeer
      summary: A peer leaves (its own token, or the owner's).
      description: Logs `peer_left` with reason `left`, and `partition_changed` for an actor.
      security:
        - bearer: []
      responses:
        '204': {description: Left.}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '500': {$ref: '#/components/responses/Internal'}

  /api/v1/sessions/{id}/peers/{peer}/heartbeat:
    parameters:
      - $ref: '#/components/parameters/SessionIdParam'
      - $ref: '#/components/parameters/PeerIdParam'
    post:
      tags: [peers]
      operationId: heartbeat
      summary: The peer is alive (that peer's token), optionally with its stats.
      description: |
        Stats (at most 32 numbers) replace the peer's `stats` and are streamed as a `stats`
        event (not logged). The response tells the peer whether its partition is stale.
      security:
        - bearer: []
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/HeartbeatRequest'}
      responses:
        '200':
          description: Noted.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/HeartbeatResponse'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '500': {$ref: '#/components/responses/Internal'}

  /api/v1/sessions/{id}/peers/{peer}/control:
    parameters:
      - $ref: '#/components/parameters/SessionIdParam'
      - $ref: '#/components/parameters/PeerIdParam'
    get:
      tags: [peers]
      operationId: peerControl
      summary: The peer's control WebSocket (that peer's token).
      description: |
        A WebSocket only (RFC 6455 upgrade); the token comes in the Authorization header or as
        `?token=`. The coordinator sends ControlMessage texts: first `hello` with the peer's
        partition, then `partition` on every re-plan, `poke` for each poke routed to this peer,
        and every event of the session. The peer may send PeerControlMessage texts
        (`heartbeat`, which counts as a heartbeat; one not understood gets an `error` message
        back). Closing the socket drops the peer at once (`peer_left`, reason `disconnected`). A request that is not an upgrade is 426
        `upgrade_required`.
      security:
        - bearer: []
        - tokenQuery: []
      parameters:
        - $ref: '#/components/parameters/TokenQueryParam'
      x-websocket:
        server-messages: {$ref: '#/components/schemas/ControlMessage'}
        client-messages: {$ref: '#/components/schemas/PeerControlMessage'}
      responses:
        '101': {description: Switching Protocols; ControlMessage texts follow.}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '426': {$ref: '#/components/responses/UpgradeRequired'}
        '500': {$ref: '#/components/responses/Internal'}

  /api/v1/sessions/{id}/partition:
    parameters:
      - $ref: '#/components/parameters/SessionIdParam'
    get:
      tags: [partition]
      operationId: getPartition
      summary: The session's current partition (a private session's needs a token).
      security:  # none, or (a private session's) a token
        - {}
        - bearer: []
      responses:
        '200':
          description: The partition.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Partition'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '500': {$ref: '#/components/responses/Internal'}
    post:
      tags: [partition]
      operationId: moveInterest
      summary: Move an actor's point of interest and re-plan (that actor's token, or the owner's).
      description: |
        Returns the new partition (a higher version) and logs `partition_changed`. 409 when
        the peer is a viewer; 404 when it is not a peer of the session.
      security:
        - bearer: []
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/MoveInterestRequest'}
      responses:
        '200':
          description: Re-planned.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Partition'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '500': {$ref: '#/components/responses/Internal'}

  /api/v1/sessions/{id}/pokes:
    parameters:
      - $ref: '#/components/parameters/SessionIdParam'
    post:
      tags: [partition]
      operationId: poke
      summary: Poke the surface (the owner's or any peer's token).
      description: |
        The poke is sent to every actor's control WebSocket (a poke's radius can reach tiles
        of several actors; each applies its force on the nodes it integrates, from the same
        onset) and logged as a `poke` event; routed_to names the actor that owns the tile of the
        poke's nearest node on the physics grid. The poke is checked as a scene's poke is (face
        on its level, barycentric weights summing to 1). 409 when the session has no actor.
      security:
        - bearer: []
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/Poke'}
      responses:
        '202':
          description: Routed.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/PokeRouted'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '500': {$ref: '#/components/responses/Internal'}

  /api/v1/sessions/{id}/picks:
    parameters:
      - $ref: '#/components/parameters/SessionIdParam'
    post:
      tags: [frames]
      operationId: pick
      summary: Click on a frame (the owner's or any peer's token); the rendering peer turns it into a poke.
      description: |
        A pixel (`x`, `y`) of a picture drawn for `view` (a View, as the observer asked for it),
        with the force to press there. The coordinator cannot find the face under the pixel (it
        holds no surface); it forwards the pick, numbered, to the rendering peer's upload
        WebSocket as a `pick` message, and the renderer ray-casts it and posts the poke
        (POST /pokes). `x` must be a pixel column of the view (0 <= x < width) and `y` a row
        (0 <= y < height); a fault is 400 `invalid_field` naming the field (`x`,
        `view.camera.fov_deg`, ...). 409 when nobody renders the session.
      security:
        - bearer: []
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/PickRequest'}
      responses:
        '202':
          description: Forwarded to the renderer.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/PickForwarded'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '500': {$ref: '#/components/responses/Internal'}

  /api/v1/sessions/{id}/frames:
    parameters:
      - $ref: '#/components/parameters/SessionIdParam'
    get:
      tags: [frames]
      operationId: observeFrames
      summary: An observer's frame stream (a WebSocket; a private session's needs a token).
      description: |
        A WebSocket only (RFC 6455 upgrade); a request that is not an upgrade is 426
        `upgrade_required`. The coordinator's first message is `hello`, with the rendering
        peer (null while nobody renders); `renderer` follows whenever the rendering peer comes
        or goes.

        The observer sends ObserverMessage texts. `view` asks for a View (size, JPEG quality,
        camera, tint) and is answered with `view` and the view's id; observers asking for equal
        views (after defaults) share one id and one rendering. A view the coordinator refuses
        is answered with `error` (its `field` the path of the field at fault, as
        `message.view.camera.distance`; no `field` when the text is not JSON) and changes
        nothing: the observer keeps the view it had. `pause` stops the frames (answered with
        `paused`); a view nobody watches any more is forgotten.

        Frames come as binary messages (FrameMessage: `MFR1`, the metadata's length, FrameMeta
        JSON, a JPEG), the bytes the renderer uploaded, only those of the observer's view. An
        observer that reads slowly gets the newest frame not yet written, never a queue of
        them; text messages it reads too slowly are dropped oldest first and announced with
        `dropped`. The stream is closed when the session is deleted.

        A private session's stream needs its viewer token, the owner's or a peer's (`?token=`
        or Authorization): 401 without, 403 with another. 409 `limit_reached` when the session
        has its most observers (`--max-observers`, event and frame streams together).
      x-websocket:
        server-messages: {$ref: '#/components/schemas/FrameStreamMessage'}
        server-binary-messages: {$ref: '#/components/schemas/FrameMessage'}
        client-messages: {$ref: '#/components/schemas/ObserverMessage'}
      security:  # none, or (a private session's) a token
        - {}
        - bearer: []
        - tokenQuery: []
      responses:
        '101': {description: Switching Protocols; FrameStreamMessage texts and FrameMessage binaries follow.}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '426': {$ref: '#/components/responses/UpgradeRequired'}
        '500': {$ref: '#/components/responses/Internal'}

  /api/v1/sessions/{id}/peers/{peer}/frames:
    parameters:
      - $ref: '#/components/parameters/SessionIdParam'
      - $ref: '#/components/parameters/PeerIdParam'
    get:
      tags: [frames]
      operationId: uploadFrames
      summary: The rendering peer's frame upload WebSocket (that peer's token).
      description: |
        A WebSocket only (RFC 6455 upgrade); the token comes in the Authorization header or as
        `?token=`, and must be this peer's (the owner's or another peer's is 403). One peer of a
        session renders at a time: while another peer's upload connection is open, the upgrade
        is 409 `conflict` (the same peer connecting again replaces its connection). A request
        that is not an upgrade is 426 `upgrade_required`.

        The coordinator sends FrameUploadMessage texts: `views`, every view observers watch
        with its id, on connecting and whenever that set changes (possibly empty); `taken` when
        an observer's connection has written a frame of a view (the frame number it was up to:
        a renderer keeps only a few frames of a view in flight past the last one taken, so it
        draws at the pace of the fastest observer); `pick` for each POST /picks; `error` for a
        binary message that is not a valid frame (the connection stays open).

        The renderer sends binary FrameMessages; each is relayed, as it is, to every observer
        of the view its metadata names (a frame of a view nobody watches is dropped). Text
        messages are ignored. When the connection closes, or the peer leaves or times out,
        observers are told `renderer` null.
      security:
        - bearer: []
        - tokenQuery: []
      parameters:
        - $ref: '#/components/parameters/TokenQueryParam'
      x-websocket:
        server-messages: {$ref: '#/components/schemas/FrameUploadMessage'}
        client-binary-messages: {$ref: '#/components/schemas/FrameMessage'}
      responses:
        '101': {description: Switching Protocols; FrameUploadMessage texts follow.}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '426': {$ref: '#/components/responses/UpgradeRequired'}
        '500': {$ref: '#/components/responses/Internal'}

  /api/v1/sessions/{id}/events:
    parameters:
      - $ref: '#/components/parameters/SessionIdParam'
    get:
      tags: [events]
      operationId: getEvents
      summary: The session's event log, or (as a WebSocket) its live stream.
      description: |
        Plain GET: the persisted log, events with seq > `after`, oldest first, at most `limit`.
        `stats` events are never logged.

        A private session's log and stream need its viewer token, the owner's or a peer's
        (Authorization; `?token=` on the stream): 401 without, 403 with another.

        With `Upgrade: websocket`: the live stream (409 `limit_reached` when the session has
        its most observers, `--max-observers`). The first message is
        `hello` with the log's last seq; with `?after=` the logged events after that seq are
        replayed next (at most 1000); then every event as it happens (stats included). A client that reads too
        slowly loses the oldest queued messages and is told with `dropped`. The stream closes
        after `session_deleted`.
      parameters:
        - name: after
          in: query
          description: Only events with a larger seq (default 0, every event).
          schema: {type: integer, minimum: 0}
        - name: limit
          in: query
          description: At most this many events (default 1000, at most 10000).
          schema: {type: integer, minimum: 1, maximum: 10000}
      x-websocket:
        server-messages: {$ref: '#/components/schemas/EventStreamMessage'}
      security:  # none, or (a private session's) a token
        - {}
        - bearer: []
        - tokenQuery: []
      responses:
        '101': {description: Switching Protocols; EventStreamMessage texts follow.}
        '200':
          description: The logged events.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/EventList'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '500': {$ref: '#/components/responses/Internal'}

components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: An owner, peer or (reading a private session) viewer token, 64 lowercase hex characters.
    tokenQuery:
      type: apiKey
      in: query
      name: token
      description: The WebSocket routes only, for clients that cannot set headers (browsers).

  parameters:
    SessionIdParam:
      name: id
      in: path
      required: true
      description: The session id (anything else is 404).
      schema: {$ref: '#/components/schemas/SessionId'}
    PeerIdParam:
      name: peer
      in: path
      required: true
      description: The peer id within the session (anything else is 404).
      schema: {$ref: '#/components/schemas/PeerId'}
    TokenQueryParam:
      name: token
      in: query
      description: The peer's token, instead of the Authorization header.
      schema: {$ref: '#/components/schemas/Token'}

  responses:
    BadRequest:
      description: '`invalid_json` (the body is not JSON) or `invalid_field` (`field` names it).'
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Unauthorized:
      description: '`unauthorized`: no bearer token.'
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Forbidden:
      description: '`forbidden`: the token is not one this route accepts here.'
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    NotFound:
      description: '`not_found`: no such session or peer.'
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    MethodNotAllowed:
      description: '`method_not_allowed`: a method this document does not give the path; `Allow` lists those it does.'
      headers:
        Allow:
          schema: {type: string}
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Conflict:
      description: '`conflict`: the request is valid but the session''s state forbids it (see the route).'
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    PayloadTooLarge:
      description: '`payload_too_large`: a JSON body over 1 MiB, geometry over 64 MiB (the defaults of --max-body and --max-geometry) or headers over 8 KiB.'
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    UnsupportedMediaType:
      description: '`unsupported_media_type`: JSON bodies must be JSON (application/json), geometry application/octet-stream.'
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    UpgradeRequired:
      description: '`upgrade_required`: this route is a WebSocket; send an RFC 6455 upgrade.'
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Internal:
      description: '`internal`: a fault of the coordinator; the message says what.'
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}

  schemas:
    # ---- scalars
    SessionId:
      type: string
      pattern: '^[0-9a-f]{16}$'
    PeerId:
      type: integer
      minimum: 1
      maximum: 4294967295
    Token:
      type: string
      pattern: '^[0-9a-f]{64}$'
    Time:
      description: RFC 3339, UTC, milliseconds.
      type: string
      format: date-time
      pattern: '^[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}\.[0-9]{3}Z$'
    Endpoint:
      description: The peer's UDP address, host:port with an IPv4 address or a bracketed IPv6 one.
      type: string
      pattern: '^([0-9]{1,3}(\.[0-9]{1,3}){3}|\[[0-9A-Fa-f:.]+\]):[0-9]{1,5}$'
    Role:
      enum: [actor, viewer]
    Seq:
      type: integer
      minimum: 1
    Stats:
      description: |
        A peer's figures by name, at most 32. `membrane-peer` sends running totals (the page's
        charts difference them): `steps`, `simulated_s`, `bytes_in`, `bytes_out`, `dropped`;
        `error_sum` (the sum over its accepted steps of the adaptive integrator's error norm,
        the estimate over the tolerance: accepted when <= 1; absent for a fixed step or a
        viewer); and now-values `owned_tiles`, `behind_s`.
      type: object
      maxProperties: 32
      additionalProperties: {type: number}
    PointOfInterest:
      description: The face an actor works on; the planner gives it the tiles around it.
      type: object
      additionalProperties: false
      required: [level, face]
      properties:
        level: {$ref: '#/components/schemas/Level'}
        face: {type: integer, minimum: 0, maximum: 16777215}

    Error:
      type: object
      additionalProperties: false
      required: [error]
      properties:
        error:
          type: object
          additionalProperties: false
          required: [status, code, message]
          properties:
            status: {type: integer, minimum: 400, maximum: 599}
            code:
              enum: [invalid_json, invalid_field, invalid_target, unauthorized, forbidden, not_found, limit_reached,
                     method_not_allowed, conflict, payload_too_large, unsupported_media_type, upgrade_required,
                     internal]
            message: {type: string, minLength: 1}
            field: {type: string, minLength: 1}

    Health:
      type: object
      additionalProperties: false
      required: [status, sessions, peers, uptime_s]
      properties:
        status: {const: ok}
        sessions: {type: integer, minimum: 0}
        peers: {type: integer, minimum: 0}
        uptime_s: {type: number, minimum: 0}

    # ---- sessions
    CreateSessionRequest:
      type: object
      additionalProperties: false
      required: [scene]
      properties:
        scene: {$ref: '#/components/schemas/Scene'}
        heartbeat_timeout_s:
          description: Seconds of silence after which a peer is dropped.
          type: number
          minimum: 0.1
          maximum: 3600
          default: 2
        private:
          description: |
            Observers need a token: reading the session, its geometry, partition and event
            log, and opening its event and frame streams, take its viewer token (in the
            response), the owner's or one of its peers' (401 without one, 403 with another).
          type: boolean
          default: false
    CreateSessionResponse:
      type: object
      additionalProperties: false
      required: [session, owner_token]
      properties:
        session: {$ref: '#/components/schemas/Session'}
        owner_token: {$ref: '#/components/schemas/Token'}
        viewer_token:
          description: A private session's (only then), for its observers; it reads, it never writes.
          allOf: [{$ref: '#/components/schemas/Token'}]
    Session:
      type: object
      additionalProperties: false
      required: [id, name, created_at, heartbeat_timeout_s, private, scene, has_geometry, peers, partition_version]
      properties:
        id: {$ref: '#/components/schemas/SessionId'}
        name: {description: The scene's name., type: string}
        created_at: {$ref: '#/components/schemas/Time'}
        heartbeat_timeout_s: {type: number, minimum: 0.1, maximum: 3600}
        private: {description: Observers need its viewer token (CreateSessionRequest.private)., type: boolean}
        scene: {$ref: '#/components/schemas/Scene'}
        has_geometry: {type: boolean}
        peers:
          description: At most 64 with the default --max-peers (1024 at most with any).
          type: array
          maxItems: 1024
          items: {$ref: '#/components/schemas/Peer'}
        partition_version: {type: integer, minimum: 0}
    SessionSummary:
      type: object
      additionalProperties: false
      required: [id, name, created_at, peer_count, has_geometry, private]
      properties:
        id: {$ref: '#/components/schemas/SessionId'}
        name:
          type: [string, "null"]
          description: the scene's name; null in the session list for a private session (reading the session itself, with its token, gives it)
        created_at: {$ref: '#/components/schemas/Time'}
        peer_count: {type: integer, minimum: 0, maximum: 1024}
        has_geometry: {type: boolean}
        private: {type: boolean}
    SessionList:
      type: object
      additionalProperties: false
      required: [sessions]
      properties:
        sessions:
          type: array
          items: {$ref: '#/components/schemas/SessionSummary'}

    # ---- peers
    Peer:
      type: object
      additionalProperties: false
      required: [id, role, endpoint, joined_at, last_seen_at, connected, point_of_interest, stats]
      properties:
        id: {$ref: '#/components/schemas/PeerId'}
        role: {$ref: '#/components/schemas/Role'}
        endpoint: {$ref: '#/components/schemas/Endpoint'}
        joined_at: {$ref: '#/components/schemas/Time'}
        last_seen_at: {$ref: '#/components/schemas/Time'}
        connected: {description: Whether its control WebSocket is open., type: boolean}
        point_of_interest:
          oneOf:
            - {$ref: '#/components/schemas/PointOfInterest'}
            - {type: 'null'}
        stats:
          description: Its last heartbeat's stats; null before any.
          oneOf:
            - {$ref: '#/components/schemas/Stats'}
            - {type: 'null'}
    JoinPeerRequest:
      type: object
      additionalProperties: false
      required: [role, endpoint]
      properties:
        role: {$ref: '#/components/schemas/Role'}
        endpoint: {$ref: '#/components/schemas/Endpoint'}
        point_of_interest: {$ref: '#/components/schemas/PointOfInterest'}
    JoinPeerResponse:
      type: object
      additionalProperties: false
      required: [peer, peer_token, session_key, peers, partition]
      properties:
        peer: {$ref: '#/components/schemas/Peer'}
        peer_token: {$ref: '#/components/schemas/Token'}
        session_key:
          description: The key of the session's packet MACs (hex of 32 bytes), the same for every peer.
          type: string
          pattern: '^[0-9a-f]{64}$'
        peers:
          description: The session's other peers.
          type: array
          maxItems: 63
          items: {$ref: '#/components/schemas/Peer'}
        partition: {$ref: '#/components/schemas/Partition'}
    HeartbeatRequest:
      type: object
      additionalProperties: false
      properties:
        stats: {$ref: '#/components/schemas/Stats'}
    HeartbeatResponse:
      type: object
      additionalProperties: false
      required: [partition_version, heartbeat_timeout_s]
      properties:
        partition_version: {type: integer, minimum: 0}
        heartbeat_timeout_s: {type: number, minimum: 0.1, maximum: 3600}

    # ---- partitions and pokes
    Partition:
      description: |
        protocol/include/membrane/protocol/partition.hpp: owners[i] is the actor that simulates
        tile i of depth tile_depth (both quad-tree roots, row-major: 2 * 4^tile_depth tiles);
        actors and owners are empty when the session has no actor.
      type: object
      additionalProperties: false
      required: [version, level, tile_depth, actors, owners, imbalance, cut_edges, fragments, planning_ms]
      properties:
        version: {type: integer, minimum: 0}
        level: {$ref: '#/components/schemas/Level'}
        tile_depth: {type: integer, minimum: 0, maximum: 11}
        actors:
          type: array
          uniqueItems: true
          items: {$ref: '#/components/schemas/PeerId'}
        owners:
          type: array
          items: {$ref: '#/components/schemas/PeerId'}
        imbalance: {type: number, minimum: 0}
        cut_edges: {type: integer, minimum: 0}
        fragments: {type: integer, minimum: 0}
        planning_ms: {type: number, minimum: 0}
    PartitionSummary:
      description: A Partition without its owners (what partition_changed events carry).
      type: object
      additionalProperties: false
      required: [version, level, tile_depth, actors, imbalance, cut_edges, fragments, planning_ms]
      properties:
        version: {type: integer, minimum: 0}
        level: {$ref: '#/components/schemas/Level'}
        tile_depth: {type: integer, minimum: 0, maximum: 11}
        actors:
          type: array
          uniqueItems: true
          items: {$ref: '#/components/schemas/PeerId'}
        imbalance: {type: number, minimum: 0}
        cut_edges: {type: integer, minimum: 0}
        fragments: {type: integer, minimum: 0}
        planning_ms: {type: number, minimum: 0}
    MoveInterestRequest:
      type: object
      additionalProperties: false
      required: [peer_id, point_of_interest]
      properties:
        peer_id: {$ref: '#/components/schemas/PeerId'}
        point_of_interest: {$ref: '#/components/schemas/PointOfInterest'}
    PokeRouted:
      type: object
      additionalProperties: false
      required: [routed_to, node, tile, delivered, delivered_to]
      properties:
        routed_to: {description: 'The actor owning the poked point (every actor gets the poke).', $ref: '#/components/schemas/PeerId'}
        node: {description: The distinct node of the physics grid nearest the poke., type: integer, minimum: 0}
        tile:
          description: |
            The tile (of the partition's tile_depth d) that owns the node, as its code
            (protocol/include/membrane/protocol/tiles.hpp, TileId::code: 2 (4^d - 1) / 3 + root 4^d + row 2^d
            + col): owners[tile - 2 (4^d - 1) / 3] is routed_to.
          type: integer
          minimum: 0
        delivered: {description: Whether routed_to's control WebSocket was open to take it., type: boolean}
        delivered_to:
          description: The actors whose control WebSocket was open to take it, increasing.
          type: array
          items: {$ref: '#/components/schemas/PeerId'}

    # ---- events
    EventList:
      type: object
      additionalProperties: false
      required: [events]
      properties:
        events:
          type: array
          maxItems: 10000
          items: {$ref: '#/components/schemas/Event'}
    Event:
      description: |
        One entry of a session's log (seq counts from 1 per session) or of its stream. `stats`
        events are streamed only, never logged.
      oneOf:
        - {$ref: '#/components/schemas/SessionCreatedEvent'}
        - {$ref: '#/components/schemas/GeometryUploadedEvent'}
        - {$ref: '#/components/schemas/SessionDeletedEvent'}
        - {$ref: '#/components/schemas/SessionExpiredEvent'}
        - {$ref: '#/components/schemas/PeerJoinedEvent'}
        - {$ref: '#/components/schemas/PeerLeftEvent'}
        - {$ref: '#/components/schemas/PeerTimedOutEvent'}
        - {$ref: '#/components/schemas/PartitionChangedEvent'}
        - {$ref: '#/components/schemas/PokeEvent'}
        - {$ref: '#/components/schemas/StatsEvent'}
      discriminator:
        propertyName: type
        mapping:
          session_created: '#/components/schemas/SessionCreatedEvent'
          geometry_uploaded: '#/components/schemas/GeometryUploadedEvent'
          session_deleted: '#/components/schemas/SessionDeletedEvent'
          session_expired: '#/components/schemas/SessionExpiredEvent'
          peer_joined: '#/components/schemas/PeerJoinedEvent'
          peer_left: '#/components/schemas/PeerLeftEvent'
          peer_timed_out: '#/components/schemas/PeerTimedOutEvent'
          partition_changed: '#/components/schemas/PartitionChangedEvent'
          poke: '#/components/schemas/PokeEvent'
          stats: '#/components/schemas/StatsEvent'
    SessionCreatedEvent:
      type: object
      additionalProperties: false
      required: [seq, time, type, session]
      properties:
        seq: {$ref: '#/components/schemas/Seq'}
        time: {$ref: '#/components/schemas/Time'}
        type: {const: session_created}
        session: {$ref: '#/components/schemas/SessionSummary'}
    GeometryUploadedEvent:
      type: object
      additionalProperties: false
      required: [seq, time, type, level]
      properties:
        seq: {$ref: '#/components/schemas/Seq'}
        time: {$ref: '#/components/schemas/Time'}
        type: {const: geometry_uploaded}
        level: {$ref: '#/components/schemas/Level'}
    SessionDeletedEvent:
      type: object
      additionalProperties: false
      required: [seq, time, type]
      properties:
        seq: {$ref: '#/components/schemas/Seq'}
        time: {$ref: '#/components/schemas/Time'}
        type: {const: session_deleted}
    SessionExpiredEvent:
      description: Streamed, never logged, before the streams of a session that was idle too long close (see Idle sessions).
      type: object
      additionalProperties: false
      required: [seq, time, type]
      properties:
        seq: {$ref: '#/components/schemas/Seq'}
        time: {$ref: '#/components/schemas/Time'}
        type: {const: session_expired}
    PeerJoinedEvent:
      type: object
      additionalProperties: false
      required: [seq, time, type, peer]
      properties:
        seq: {$ref: '#/components/schemas/Seq'}
        time: {$ref: '#/components/schemas/Time'}
        type: {const: peer_joined}
        peer: {$ref: '#/components/schemas/Peer'}
    PeerLeftEvent:
      type: object
      additionalProperties: false
      required: [seq, time, type, peer_id, reason]
      properties:
        seq: {$ref: '#/components/schemas/Seq'}
        time: {$ref: '#/components/schemas/Time'}
        type: {const: peer_left}
        peer_id: {$ref: '#/components/schemas/PeerId'}
        reason:
          description: '`left`: DELETE of the peer; `disconnected`: its control WebSocket closed.'
          enum: [left, disconnected]
    PeerTimedOutEvent:
      type: object
      additionalProperties: false
      required: [seq, time, type, peer_id]
      properties:
        seq: {$ref: '#/components/schemas/Seq'}
        time: {$ref: '#/components/schemas/Time'}
        type: {const: peer_timed_out}
        peer_id: {$ref: '#/components/schemas/PeerId'}
    PartitionChangedEvent:
      type: object
      additionalProperties: false
      required: [seq, time, type, partition]
      properties:
        seq: {$ref: '#/components/schemas/Seq'}
        time: {$ref: '#/components/schemas/Time'}
        type: {const: partition_changed}
        partition: {$ref: '#/components/schemas/PartitionSummary'}
    PokeEvent:
      type: object
      additionalProperties: false
      required: [seq, time, type, poke, routed_to, delivered_to]
      properties:
        seq: {$ref: '#/components/schemas/Seq'}
        time: {$ref: '#/components/schemas/Time'}
        type: {const: poke}
        poke: {$ref: '#/components/schemas/Poke'}
        routed_to: {$ref: '#/components/schemas/PeerId'}
        delivered_to:
          type: array
          items: {$ref: '#/components/schemas/PeerId'}
    StatsEvent:
      type: object
      additionalProperties: false
      required: [seq, time, type, peer_id, stats]
      properties:
        seq: {$ref: '#/components/schemas/Seq'}
        time: {$ref: '#/components/schemas/Time'}
        type: {const: stats}
        peer_id: {$ref: '#/components/schemas/PeerId'}
        stats: {$ref: '#/components/schemas/Stats'}

    # ---- WebSocket messages
    EventStreamMessage:
      description: A text message of the events WebSocket.
      oneOf:
        - {$ref: '#/components/schemas/EventsHello'}
        - {$ref: '#/components/schemas/Dropped'}
        - {$ref: '#/components/schemas/Event'}
    EventsHello:
      type: object
      additionalProperties: false
      required: [type, session, last_seq]
      properties:
        type: {const: hello}
        session: {$ref: '#/components/schemas/SessionId'}
        last_seq: {description: The log's last seq (0 for none)., type: integer, minimum: 0}
    Dropped:
      description: This client read too slowly; its oldest `count` queued messages were dropped.
      type: object
      additionalProperties: false
      required: [type, count]
      properties:
        type: {const: dropped}
        count: {type: integer, minimum: 1}
    ControlMessage:
      description: A text message the coordinator sends on a peer's control WebSocket.
      oneOf:
        - {$ref: '#/components/schemas/ControlHello'}
        - {$ref: '#/components/schemas/ControlPartition'}
        - {$ref: '#/components/schemas/ControlPoke'}
        - {$ref: '#/components/schemas/ControlError'}
        - {$ref: '#/components/schemas/Dropped'}
        - {$ref: '#/components/schemas/Event'}
    ControlHello:
      type: object
      additionalProperties: false
      required: [type, peer_id, partition]
      properties:
        type: {const: hello}
        peer_id: {$ref: '#/components/schemas/PeerId'}
        partition: {$ref: '#/components/schemas/Partition'}
    ControlPartition:
      type: object
      additionalProperties: false
      required: [type, partition]
      properties:
        type: {const: partition}
        partition: {$ref: '#/components/schemas/Partition'}
    ControlPoke:
      description: A poke for this peer to apply.
      type: object
      additionalProperties: false
      required: [type, poke]
      properties:
        type: {const: poke}
        poke: {$ref: '#/components/schemas/Poke'}
    ControlError:
      description: The reply to a message from the peer that was not understood; the connection stays open.
      type: object
      additionalProperties: false
      required: [type, message]
      properties:
        type: {const: error}
        message: {type: string, minLength: 1}
    PeerControlMessage:
      description: A text message a peer sends on its control WebSocket.
      oneOf:
        - type: object
          additionalProperties: false
          required: [type]
          properties:
            type: {const: heartbeat}
            stats: {$ref: '#/components/schemas/Stats'}

    # ---- frames (protocol/include/membrane/protocol/frame.hpp)
    Camera:
      description: |
        An orbit around the surface's centre (its bounding box's centre), looking at it, y up:
        azimuth about the vertical axis and elevation above the horizontal plane, in radians;
        distance from the centre in the surface's bounding radii; fov_deg the vertical field
        of view.
      type: object
      additionalProperties: false
      properties:
        azimuth: {type: number, default: 0.6}
        elevation: {type: number, minimum: -1.55, maximum: 1.55, default: 0.3}
        distance: {type: number, minimum: 1.05, maximum: 100, default: 3}
        fov_deg: {type: number, minimum: 5, maximum: 120, default: 40}
    View:
      description: |
        What an observer watches: the picture's size in pixels, its JPEG quality, the camera,
        and whether each actor's tiles are tinted in its own colour. Every field is optional
        (these defaults); views equal after defaults are one view.
      type: object
      additionalProperties: false
      properties:
        width: {type: integer, minimum: 16, maximum: 1920, default: 640}
        height: {type: integer, minimum: 16, maximum: 1080, default: 480}
        quality: {type: integer, minimum: 1, maximum: 100, default: 80}
        tint: {type: boolean, default: false}
        camera: {$ref: '#/components/schemas/Camera'}
    FullView:
      description: A View with every field given, as the coordinator sends views.
      allOf:
        - {$ref: '#/components/schemas/View'}
      required: [width, height, quality, tint, camera]
      properties:
        camera: {required: [azimuth, elevation, distance, fov_deg]}
    ViewId:
      description: The coordinator's id of a view observers watch, from 1 per session.
      type: integer
      minimum: 1
    FrameMeta:
      description: |
        What a frame says of itself: the JSON after a FrameMessage's length (at most 4096
        bytes). `view` is the ViewId it was drawn for, `spec` the View drawn.
      type: object
      additionalProperties: false
      required: [view, frame, step, time, partition_version, level_drawn, triangles, pokes, render_ms, spec]
      properties:
        view: {type: integer, minimum: 0}
        frame: {description: The renderer's count of frames of this view, from 1., type: integer, minimum: 0}
        step: {description: The rendering peer's simulated step., type: integer, minimum: 0}
        time: {description: s, simulated, of the state drawn., type: number}
        partition_version: {description: Of the plan whose owners tint the tiles., type: integer, minimum: 0}
        level_drawn: {description: Grid level of the surface drawn., $ref: '#/components/schemas/Level'}
        triangles: {type: integer, minimum: 0}
        pokes: {description: Pokes the rendering peer had heard of when it drew this., type: integer, minimum: 0}
        render_ms: {description: Drawing, reading back and JPEG encoding., type: number, minimum: 0}
        spec: {$ref: '#/components/schemas/View'}
    FrameMessage:
      description: |
        A frame: one binary WebSocket message, little-endian. Offset 0, 4 bytes: the magic
        `MFR1` (the version in its last byte); offset 4, u32: n, the length of the metadata;
        offset 8, n bytes: the metadata, UTF-8 JSON (FrameMeta); offset 8 + n to the end: the
        JPEG (it starts FF D8). At most 4194304 bytes in all.
      type: string
      contentEncoding: binary
      maxLength: 4194304
    PickRequest:
      type: object
      additionalProperties: false
      required: [view, x, y, force_n, duration_s]
      properties:
        view: {description: The view the picture was drawn for., $ref: '#/components/schemas/View'}
        x: {description: 'Pixel column from the left, 0 <= x < view.width.', type: number, minimum: 0}
        y: {description: 'Pixel row from the top, 0 <= y < view.height.', type: number, minimum: 0}
        force_n: {description: N pressing into the surface; negative pulls outward., type: number}
        radius_m: {type: number, minimum: 0, default: 0}
        duration_s: {type: number, exclusiveMinimum: 0}
    PickForwarded:
      type: object
      additionalProperties: false
      required: [pick, renderer]
      properties:
        pick: {description: The pick's number, from 1 per session (the `pick` message's)., type: integer, minimum: 1}
        renderer: {description: The rendering peer it was forwarded to., $ref: '#/components/schemas/PeerId'}
    RendererPeer:
      description: The rendering peer, null while nobody renders.
      oneOf:
        - {$ref: '#/components/schemas/PeerId'}
        - {type: 'null'}
    FrameStreamMessage:
      description: A text message the coordinator sends on an observer's frame WebSocket.
      oneOf:
        - {$ref: '#/components/schemas/FramesHello'}
        - {$ref: '#/components/schemas/FramesView'}
        - {$ref: '#/components/schemas/FramesPaused'}
        - {$ref: '#/components/schemas/FramesRenderer'}
        - {$ref: '#/components/schemas/FramesError'}
        - {$ref: '#/components/schemas/Dropped'}
    FramesHello:
      type: object
      additionalProperties: false
      required: [type, session, renderer]
      properties:
        type: {const: hello}
        session: {$ref: '#/components/schemas/SessionId'}
        renderer: {$ref: '#/components/schemas/RendererPeer'}
    FramesView:
      description: The answer to a `view` message; frames of view_id follow.
      type: object
      additionalProperties: false
      required: [type, view_id, renderer]
      properties:
        type: {const: view}
        view_id: {$ref: '#/components/schemas/ViewId'}
        renderer: {$ref: '#/components/schemas/RendererPeer'}
    FramesPaused:
      description: The answer to a `pause` message; no frames follow until the next `view`.
      type: object
      additionalProperties: false
      required: [type]
      properties:
        type: {const: paused}
    FramesRenderer:
      description: The rendering peer came (its id) or went (null).
      type: object
      additionalProperties: false
      required: [type, peer]
      properties:
        type: {const: renderer}
        peer: {$ref: '#/components/schemas/RendererPeer'}
    FramesError:
      description: The reply to a message that was refused; nothing changed and the connection stays open.
      type: object
      additionalProperties: false
      required: [type, message]
      properties:
        type: {const: error}
        field: {description: 'The field at fault, from `message` (`message.view.width`).', type: string, minLength: 1}
        message: {type: string, minLength: 1}
    ObserverMessage:
      description: A text message an observer sends on its frame WebSocket.
      oneOf:
        - type: object
          additionalProperties: false
          required: [type, view]
          properties:
            type: {const: view}
            view: {$ref: '#/components/schemas/View'}
        - type: object
          additionalProperties: false
          required: [type]
          properties:
            type: {const: pause}
    FrameUploadMessage:
      description: A text message the coordinator sends on the rendering peer's upload WebSocket.
      oneOf:
        - {$ref: '#/components/schemas/RenderViews'}
        - {$ref: '#/components/schemas/FrameTaken'}
        - {$ref: '#/components/schemas/PickForward'}
        - {$ref: '#/components/schemas/ControlError'}
        - {$ref: '#/components/schemas/Dropped'}
    RenderViews:
      description: Every view observers watch now (possibly none), by increasing id.
      type: object
      additionalProperties: false
      required: [type, views]
      properties:
        type: {const: views}
        views:
          type: array
          items:
            type: object
            additionalProperties: false
            required: [id, view]
            properties:
              id: {$ref: '#/components/schemas/ViewId'}
              view: {$ref: '#/components/schemas/FullView'}
    FrameTaken:
      description: An observer's connection wrote frames of the view up to this one.
      type: object
      additionalProperties: false
      required: [type, view, frame]
      properties:
        type: {const: taken}
        view: {$ref: '#/components/schemas/ViewId'}
        frame: {type: integer, minimum: 1}
    PickForward:
      description: A POST /picks for the renderer to ray-cast and poke (the request's fields, defaults filled in).
      type: object
      additionalProperties: false
      required: [type, pick, view, x, y, force_n, radius_m, duration_s]
      properties:
        type: {const: pick}
        pick: {type: integer, minimum: 1}
        view: {$ref: '#/components/schemas/FullView'}
        x: {type: number, minimum: 0}
        y: {type: number, minimum: 0}
        force_n: {type: number}
        radius_m: {type: number, minimum: 0}
        duration_s: {type: number, exclusiveMinimum: 0}

    # ---- the scene (a copy of scenes/scene.schema.json, its $defs as Level and Poke)
    Scene:
      description: 'A scene as a scene file holds it (scenes/scene.schema.json, protocol/include/membrane/protocol/scene.hpp).
        Beyond this schema the coordinator checks what JSON Schema cannot, as membrane-peer does: a poke''s
        face exists on its level, its barycentric weights sum to 1, peers.roles has one role per expected
        peer, integrator.min_step <= integrator.max_step, geometry.sphere_base_level <= geometry.level, lockstep
        coupling only with rk4 or symplectic_euler and stiffness_update_steps 0.'
      type: object
      additionalProperties: false
      required:
      - name
      - geometry
      - levels
      properties:
        name:
          type: string
        description:
          type: string
        geometry:
          type: object
          additionalProperties: false
          required:
          - source
          - level
          properties:
            source:
              description: '"sphere", or the path of a mesh or .mgrid file relative to the scene file'
              type: string
              minLength: 1
            level:
              description: the level the geometry is built or re-meshed at
              $ref: '#/components/schemas/Level'
            sphere_base_level:
              description: 'the sphere only: central projection at this level, then subdivided and projected
                back onto the sphere after each level up to level (C++ checks it is at most level)'
              $ref: '#/components/schemas/Level'
        levels:
          type: object
          additionalProperties: false
          required:
          - physics
          properties:
            physics:
              $ref: '#/components/schemas/Level'
            network:
              description: 'default: physics'
              $ref: '#/components/schemas/Level'
            render:
              description: 'default: physics'
              $ref: '#/components/schemas/Level'
        subdivision:
          type: object
          additionalProperties: false
          properties:
            corner:
              description: butterfly rule at the four valence-3 vertices
              enum:
              - zorin
              - paper
              default: zorin
        material:
          type: object
          additionalProperties: false
          properties:
            tension:
              description: N/m
              type: number
              exclusiveMinimum: 0
              default: 1
            density:
              description: kg/m^2
              type: number
              exclusiveMinimum: 0
              default: 1
            damping:
              type: number
              minimum: 0
              default: 0.1
            foundation:
              description: stiffness per area, N/m^3
              type: number
              minimum: 0
              default: 0
        integrator:
          type: object
          additionalProperties: false
          properties:
            method:
              enum:
              - rkf45
              - rkf54
              - dopri5
              - rk4
              - symplectic_euler
              - stormer_verlet
              - verlet4
              - nystrom4
              - implicit_euler
              - implicit_trapezoid
              - implicit_bdf2
              - auto
              default: rkf45
            tolerance:
              description: 'adaptive methods: the absolute (m, m/s) and relative tolerance'
              type: number
              exclusiveMinimum: 0
              default: 1.0e-06
            abs_tolerance:
              description: 'default: tolerance'
              type: number
              exclusiveMinimum: 0
            rel_tolerance:
              description: 'default: tolerance'
              type: number
              exclusiveMinimum: 0
            min_step:
              description: s, adaptive methods; C++ also checks min_step <= max_step
              type: number
              exclusiveMinimum: 0
              default: 1.0e-09
            max_step:
              description: s, adaptive methods
              type: number
              exclusiveMinimum: 0
              default: 0.1
            dt:
              description: 's, fixed-step methods (adaptive ones: the first step)'
              type: number
              exclusiveMinimum: 0
            stiff:
              description: 'auto: when rkf45''s accepted steps sit at its stability limit, a cost model (its right-hand sides against implicit_bdf2''s factorisations, solves and predicted step) decides before anything is factored whether to switch to implicit_bdf2, on trial until its step reaches break-even; every decision is logged'
              enum:
              - auto
              - 'off'
              default: auto
            stiffness_update_steps:
              description: re-assemble K from the deformed surface every k steps; 0 = never
              type: integer
              minimum: 0
              maximum: 2147483647
              default: 0
        pokes:
          type: array
          items:
            $ref: '#/components/schemas/Poke'
        peers:
          type: object
          additionalProperties: false
          properties:
            expected:
              type: integer
              minimum: 1
              maximum: 2147483647
              default: 1
            roles:
              description: 'one role per expected peer; absent: every peer is an actor'
              type: array
              items:
                enum:
                - actor
                - viewer
            renderer:
              description: 'the role that renders for observers when observe is true: the first peer of it to connect renders, the next when that one goes; default viewer when roles names one, else actor. C++ also checks that roles, when given, names a viewer for viewer'
              enum:
              - actor
              - viewer
        network:
          description: the exchange between peers; C++ also checks that lockstep comes with rk4 or symplectic_euler
            and stiffness_update_steps 0
          type: object
          additionalProperties: false
          properties:
            coupling:
              description: 'loose: ghosts take the latest received state (any method); lockstep: ghost rings exchanged
                every step, equal to one peer'
              enum:
              - loose
              - lockstep
              default: loose
            replication_hz:
              description: tile states sent to every other peer per second
              type: number
              exclusiveMinimum: 0
              maximum: 1000
              default: 30
            encoding:
              enum:
              - raw
              - quantised
              default: quantised
            bits:
              description: 'quantised: the step is the bounding diagonal times 2^-bits'
              type: integer
              minimum: 1
              maximum: 32
              default: 16
            delta:
              description: 'quantised: against the last state the receiver acknowledged'
              type: boolean
              default: true
            compress:
              description: 'quantised: zstd where it makes a packet smaller'
              type: boolean
              default: true
            sleep_threshold:
              description: 'm and m/s: a tile whose x and v change less neither integrates nor sends; 0 = never'
              type: number
              minimum: 0
              default: 0
        observe:
          type: boolean
          default: false
    Level:
      type: integer
      minimum: 1
      maximum: 11
    Poke:
      description: protocol/include/membrane/protocol/poke.hpp
      type: object
      additionalProperties: false
      required:
      - level
      - face
      - barycentric
      - force_n
      - duration_s
      properties:
        level:
          description: the grid level that face refers to
          $ref: '#/components/schemas/Level'
        face:
          description: 0 .. 4 * 4^level - 1
          type: integer
          minimum: 0
          maximum: 16777215
        barycentric:
          description: weights of the face's three nodes, summing to 1
          type: array
          items:
            type: number
            minimum: 0
          minItems: 3
          maxItems: 3
        force_n:
          description: N along the outward normal; negative pulls inward
          type: number
        radius_m:
          type: number
          minimum: 0
          default: 0
        onset_s:
          type: number
          minimum: 0
          default: 0
        duration_s:
          type: number
          exclusiveMinimum: 0
