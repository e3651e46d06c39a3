openapi: 3.1.0
info:
  title: SkinMap platform API
  version: 0.1.0
  summary: Upload scan sessions, run reconstructions, fetch poses, volumes and reslices.
  description: |
    Served by `skinmap serve`. Every route but `GET /api/v1/health` needs
    `Authorization: Bearer TOKEN` (a token from `skinmap clinic add`). A token belongs to one
    clinic: rows of other clinics answer 404, exactly as rows that do not exist.
    Errors are `{"error": CODE, "message": TEXT}`; 422 adds `problems`.
    Limits (configurable on `skinmap serve`): request headers 16 KiB (431), JSON bodies 1 MiB
    (413), upload chunks 256 MiB and bundles 16 GiB (413), 200 requests/s per token with a
    burst of 400 (429), 60 s idle/read time-out.
    Job progress is pushed over the WebSocket at `/api/v1/ws` (messages: api/websocket.schema.json).
servers:
  - url: http://127.0.0.1:8080
security:
  - bearer: []
paths:
  /api/v1/health:
    get:
      operationId: getHealth
      summary: Liveness; needs no token.
      security: []
      responses:
        '200':
          description: The server is up.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Health'}
  /api/v1/metrics:
    get:
      operationId: getMetrics
      summary: Counters and gauges in the Prometheus text format (needs the metrics scope).
      description: |
        Server-wide figures (requests by route, connections, jobs by state of all clinics), so
        they need a token with the `metrics` scope, which `skinmap clinic add` gives only when
        asked: `skinmap clinic add ops --scopes metrics` makes an operator's token that reads
        the metrics and no clinic's rows. Clinic tokens ("read write") answer 403.
      responses:
        '200':
          description: Prometheus exposition text (version 0.0.4).
          content:
            text/plain:
              schema: {type: string}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
  /api/v1/patients:
    get:
      operationId: listPatients
      summary: The clinic's patients.
      responses:
        '200':
          description: All patients of the token's clinic.
          content:
            application/json:
              schema:
                type: object
                required: [patients]
                properties:
                  patients: {type: array, items: {$ref: '#/components/schemas/Patient'}}
        '401': {$ref: '#/components/responses/Unauthorized'}
    post:
      operationId: createPatient
      summary: A patient under the clinic's own identifier (needs the write scope).
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [external_id]
              properties:
                external_id: {type: string, minLength: 1, maxLength: 200}
      responses:
        '201':
          description: Created.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Patient'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/TooLarge'}
  /api/v1/patients/{patient_id}:
    parameters:
      - {$ref: '#/components/parameters/patient_id'}
    get:
      operationId: getPatient
      responses:
        '200':
          description: The patient.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Patient'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/patients/{patient_id}/visits:
    parameters:
      - {$ref: '#/components/parameters/patient_id'}
    get:
      operationId: listVisits
      responses:
        '200':
          description: The patient's visits in order.
          content:
            application/json:
              schema:
                type: object
                required: [visits]
                properties:
                  visits: {type: array, items: {$ref: '#/components/schemas/Visit'}}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
    post:
      operationId: createVisit
      summary: The next visit of the patient (numbered 1, 2, ...).
      requestBody:
        content:
          application/json:
            schema:
              type: object
              properties:
                label: {type: string, maxLength: 200}
                scanned_at: {type: [string, 'null'], maxLength: 40}
      responses:
        '201':
          description: Created.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Visit'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/patients/{patient_id}/skin-maps:
    parameters:
      - {$ref: '#/components/parameters/patient_id'}
    get:
      operationId: listSkinMaps
      summary: The patient's stored skin maps and the visit-to-visit transforms found by relocalization.
      responses:
        '200':
          description: Skin maps by visit, and transforms between visits.
          content:
            application/json:
              schema:
                type: object
                required: [skin_maps, visit_transforms]
                properties:
                  skin_maps: {type: array, items: {$ref: '#/components/schemas/SkinMap'}}
                  visit_transforms: {type: array, items: {$ref: '#/components/schemas/VisitTransform'}}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/patients/{patient_id}/visit-transforms:
    parameters:
      - {$ref: '#/components/parameters/patient_id'}
    get:
      operationId: listPatientVisitTransforms
      summary: The visit-to-visit transforms of the patient, each with the artifact of the session's poses in the first visit's frame.
      responses:
        '200':
          description: Transforms, oldest first.
          content:
            application/json:
              schema:
                type: object
                required: [visit_transforms]
                properties:
                  visit_transforms: {type: array, items: {$ref: '#/components/schemas/VisitTransformWithPoses'}}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/visits/{visit_id}/visit-transforms:
    parameters:
      - {$ref: '#/components/parameters/visit_id'}
    get:
      operationId: listVisitTransforms
      summary: The transforms from or to this visit.
      responses:
        '200':
          description: Transforms, oldest first.
          content:
            application/json:
              schema:
                type: object
                required: [visit_transforms]
                properties:
                  visit_transforms: {type: array, items: {$ref: '#/components/schemas/VisitTransformWithPoses'}}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/visits/{visit_id}/realignment-targets:
    parameters:
      - {$ref: '#/components/parameters/visit_id'}
    get:
      operationId: listRealignmentTargets
      summary: The probe poses stored at this visit to return to later.
      responses:
        '200':
          description: Targets, oldest first.
          content:
            application/json:
              schema:
                type: object
                required: [realignment_targets]
                properties:
                  realignment_targets: {type: array, items: {$ref: '#/components/schemas/RealignmentTarget'}}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
    post:
      operationId: createRealignmentTarget
      summary: Stores a probe pose with the camera frame and ultrasound image seen there.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [name, T_world_image, camera_frame_png, ultrasound_png]
              properties:
                name: {type: string, minLength: 1, maxLength: 200}
                T_world_image: {type: array, items: {type: number}, minItems: 16, maxItems: 16, description: 'Rigid, row-major, in the visit''s world frame (mm).'}
                camera_frame_png: {type: string, contentEncoding: base64}
                ultrasound_png: {type: string, contentEncoding: base64}
      responses:
        '201':
          description: Stored.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/RealignmentTarget'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/realignment-targets/{target_id}/camera-frame:
    parameters:
      - {$ref: '#/components/parameters/target_id'}
    get:
      operationId: getRealignmentCameraFrame
      summary: The camera frame of a realignment target.
      responses:
        '200':
          description: The PNG as stored.
          content:
            image/png: {}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/realignment-targets/{target_id}/ultrasound:
    parameters:
      - {$ref: '#/components/parameters/target_id'}
    get:
      operationId: getRealignmentUltrasound
      summary: The ultrasound image of a realignment target.
      responses:
        '200':
          description: The PNG as stored.
          content:
            image/png: {}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/visits/{visit_id}:
    parameters:
      - {$ref: '#/components/parameters/visit_id'}
    get:
      operationId: getVisit
      responses:
        '200':
          description: The visit.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Visit'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/visits/{visit_id}/sessions:
    parameters:
      - {$ref: '#/components/parameters/visit_id'}
    get:
      operationId: listSessions
      responses:
        '200':
          description: Sessions uploaded for the visit.
          content:
            application/json:
              schema:
                type: object
                required: [sessions]
                properties:
                  sessions: {type: array, items: {$ref: '#/components/schemas/Session'}}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/visits/{visit_id}/uploads:
    parameters:
      - {$ref: '#/components/parameters/visit_id'}
    post:
      operationId: createUpload
      summary: Declares a bundle (.tar, .tar.gz or .zip) by size and SHA-256; its bytes follow with PUT.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [size, sha256]
              properties:
                size: {type: integer, minimum: 1}
                sha256: {type: string, pattern: '^[0-9a-f]{64}$'}
                filename: {type: string, maxLength: 255}
                then_queue: {type: [string, 'null'], description: 'A job kind to queue once the bundle is accepted (reconstruct, relocalize).'}
      responses:
        '201':
          description: The upload, at offset 0.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Upload'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '413': {$ref: '#/components/responses/TooLarge'}
  /api/v1/uploads/{upload_id}:
    parameters:
      - {$ref: '#/components/parameters/upload_id'}
    get:
      operationId: getUpload
      summary: The upload's state and the offset to resume from.
      responses:
        '200':
          description: The upload.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Upload'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
    put:
      operationId: putUploadChunk
      summary: Appends one chunk at Upload-Offset; the last chunk validates the bundle.
      description: |
        The body streams to disk. Content-Length is required (no chunked transfer encoding).
        When the upload holds all declared bytes the server checks the SHA-256 and validates
        the bundle with the session reader; on success the session is created (201), else the
        upload is rejected (422) with the validator's full list of problems. After a crash or a
        dropped connection, GET the upload and resume from its offset; an empty PUT at the
        full size completes an upload whose last step was interrupted.
      parameters:
        - name: Upload-Offset
          in: header
          required: true
          schema: {type: integer, minimum: 0}
      requestBody:
        required: true
        content:
          application/octet-stream:
            schema: {type: string, contentEncoding: binary}
      responses:
        '200':
          description: Chunk stored; more bytes expected.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Upload'}
        '201':
          description: Complete and accepted.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/UploadAccepted'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '411':
          description: Content-Length missing.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '422': {$ref: '#/components/responses/Unprocessable'}
  /api/v1/sessions/{session_id}:
    parameters:
      - {$ref: '#/components/parameters/session_id'}
    get:
      operationId: getSession
      responses:
        '200':
          description: The session.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Session'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/jobs:
    get:
      operationId: listJobs
      parameters:
        - {name: session_id, in: query, schema: {type: integer}}
        - {name: state, in: query, schema: {$ref: '#/components/schemas/JobState'}}
      responses:
        '200':
          description: The clinic's jobs, newest first (at most 100).
          content:
            application/json:
              schema:
                type: object
                required: [jobs]
                properties:
                  jobs: {type: array, items: {$ref: '#/components/schemas/Job'}}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
    post:
      operationId: createJob
      summary: Queues a job on a session.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [session_id]
              properties:
                session_id: {type: integer}
                kind: {type: string, enum: [reconstruct, relocalize], default: reconstruct}
                params:
                  type: object
                  description: 'reconstruct: {"method": "auto" | "planar" | "slam"}; relocalize: {"map_visit_id": integer},
                    default the earliest earlier visit of the patient with a skin map. A reconstruct of a patient with
                    an earlier mapped visit also relocalizes against the first one and records a visit transform.'
      responses:
        '201':
          description: Queued.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Job'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/jobs/{job_id}:
    parameters:
      - {$ref: '#/components/parameters/job_id'}
    get:
      operationId: getJob
      responses:
        '200':
          description: The job.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Job'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/jobs/{job_id}/cancel:
    parameters:
      - {$ref: '#/components/parameters/job_id'}
    post:
      operationId: cancelJob
      summary: A queued job is cancelled at once; a running one stops at its next check.
      responses:
        '202':
          description: The job after the request.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Job'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/jobs/{job_id}/retry:
    parameters:
      - {$ref: '#/components/parameters/job_id'}
    post:
      operationId: retryJob
      summary: A failed or cancelled job goes back to the queue.
      responses:
        '202':
          description: Queued again.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Job'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
  /api/v1/jobs/{job_id}/artifacts:
    parameters:
      - {$ref: '#/components/parameters/job_id'}
    get:
      operationId: listArtifacts
      responses:
        '200':
          description: The job's outputs (recorded with its success, all or none).
          content:
            application/json:
              schema:
                type: object
                required: [artifacts]
                properties:
                  artifacts: {type: array, items: {$ref: '#/components/schemas/Artifact'}}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/artifacts/{artifact_id}:
    parameters:
      - {$ref: '#/components/parameters/artifact_id'}
    get:
      operationId: getArtifact
      responses:
        '200':
          description: The artifact's metadata.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Artifact'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/artifacts/{artifact_id}/content:
    parameters:
      - {$ref: '#/components/parameters/artifact_id'}
    get:
      operationId: downloadArtifact
      summary: 'The artifact''s bytes; one Range header (bytes=a-b, a- or -n) gives 206.'
      parameters:
        - {name: Range, in: header, schema: {type: string}}
      responses:
        '200':
          description: The whole artifact; ETag is its SHA-256.
          content:
            application/octet-stream:
              schema: {type: string, contentEncoding: binary}
        '206':
          description: The requested range, with Content-Range.
          content:
            application/octet-stream:
              schema: {type: string, contentEncoding: binary}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '416':
          description: The range lies outside the artifact.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
  /api/v1/artifacts/{artifact_id}/reslice:
    parameters:
      - {$ref: '#/components/parameters/artifact_id'}
    get:
      operationId: resliceVolume
      summary: A plane through a volume artifact as an 8-bit PNG, rendered once and then cached.
      parameters:
        - {name: center, in: query, required: true, description: 'x,y,z in mm (volume world frame)', schema: {type: string}}
        - {name: normal, in: query, required: true, description: 'x,y,z', schema: {type: string}}
        - {name: x_axis, in: query, description: 'x,y,z direction of image columns (projected into the plane); default 1,0,0', schema: {type: string}}
        - {name: pixel_mm, in: query, schema: {type: number, minimum: 0.01, maximum: 10, default: 0.2}}
        - {name: width, in: query, schema: {type: integer, minimum: 1, maximum: 2048, default: 256}}
        - {name: height, in: query, schema: {type: integer, minimum: 1, maximum: 2048, default: 256}}
      responses:
        '200':
          description: The PNG; X-Reslice-Cache says hit or miss.
          content:
            image/png:
              schema: {type: string, contentEncoding: binary}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/ws-tickets:
    post:
      operationId: createWebSocketTicket
      summary: A single-use ticket for opening the WebSocket from a browser (needs the read scope).
      description: |
        Browsers cannot set Authorization on a WebSocket, and a long-lived token must not
        travel in a URL. A ticket is random (32 bytes), valid for one upgrade within
        `ttl_s` seconds (30 by default, `skinmap serve --ws-ticket-ttl-s`), carries the
        token's clinic and scopes, and is spent when used (a second use answers 401). The
        server holds only its SHA-256, in memory, so a restart invalidates outstanding tickets.
        A ticket is not a bearer token for any other route.
      responses:
        '201':
          description: 'The ticket, shown once (Cache-Control: no-store).'
          content:
            application/json:
              schema: {$ref: '#/components/schemas/WsTicket'}
        '401': {$ref: '#/components/responses/Unauthorized'}
  /api/v1/ws:
    get:
      operationId: openWebSocket
      summary: WebSocket upgrade for job events (messages in api/websocket.schema.json).
      description: |
        Authenticated by `Authorization: Bearer TOKEN` (programs) or, without that header,
        by `?ticket=` from `POST /api/v1/ws-tickets` (browsers). Either way the socket sees
        only the clinic's jobs.
      security:
        - bearer: []
        - {}
      parameters:
        - {name: ticket, in: query, required: false, description: 'A ticket from POST /api/v1/ws-tickets (smt_ + 64 hex digits), single use.', schema: {type: string, pattern: '^smt_[0-9a-f]{64}$'}}
      responses:
        '101':
          description: Switching protocols.
        '401': {$ref: '#/components/responses/Unauthorized'}
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: 'smk_ followed by 64 hex digits, from `skinmap clinic add`; stored only as SHA-256. Scopes: read (GET routes, WebSocket tickets), write (changes), metrics (GET /api/v1/metrics only).'
  parameters:
    patient_id: {name: patient_id, in: path, required: true, schema: {type: integer, minimum: 1}}
    visit_id: {name: visit_id, in: path, required: true, schema: {type: integer, minimum: 1}}
    upload_id: {name: upload_id, in: path, required: true, schema: {type: integer, minimum: 1}}
    session_id: {name: session_id, in: path, required: true, schema: {type: integer, minimum: 1}}
    job_id: {name: job_id, in: path, required: true, schema: {type: integer, minimum: 1}}
    artifact_id: {name: artifact_id, in: path, required: true, schema: {type: integer, minimum: 1}}
    target_id: {name: target_id, in: path, required: true, schema: {type: integer, minimum: 1}}
  responses:
    BadRequest:
      description: The request is malformed; the message names the field.
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Unauthorized:
      description: No valid bearer token.
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Forbidden:
      description: The token lacks the route's scope (write for changes, metrics for /api/v1/metrics).
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    NotFound:
      description: No such row for this clinic.
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Conflict:
      description: The row's state does not allow this (duplicate, wrong offset, busy upload).
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    TooLarge:
      description: Over a configured size limit.
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Unprocessable:
      description: The bundle failed its checksum or validation; every problem is listed.
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
  schemas:
    WsTicket:
      type: object
      required: [ticket, expires_at, ttl_s, url]
      properties:
        ticket: {type: string, pattern: '^smt_[0-9a-f]{64}$'}
        expires_at: {type: integer, description: Unix seconds after which the ticket is refused.}
        ttl_s: {type: integer}
        url: {type: string, description: 'Path and query to open, relative to the server (ws: or wss: scheme).'}
    Error:
      type: object
      required: [error, message]
      properties:
        error: {type: string}
        message: {type: string}
        problems: {type: array, items: {$ref: '#/components/schemas/Problem'}}
        offset: {type: integer}
        state: {type: string}
    Problem:
      type: object
      required: [location, message]
      properties:
        location: {type: string, description: 'A file inside the bundle or a JSON path.'}
        message: {type: string}
    Health:
      type: object
      required: [status, version, schema_version]
      properties:
        status: {type: string, enum: [ok, stopping]}
        version: {type: string}
        schema_version: {type: integer}
    Patient:
      type: object
      required: [id, external_id, created_at]
      properties:
        id: {type: integer}
        external_id: {type: string}
        created_at: {type: string, format: date-time}
    Visit:
      type: object
      required: [id, patient_id, visit_number, label, scanned_at, created_at]
      properties:
        id: {type: integer}
        patient_id: {type: integer}
        visit_number: {type: integer, minimum: 1}
        label: {type: string}
        scanned_at: {type: [string, 'null']}
        created_at: {type: string, format: date-time}
    Upload:
      type: object
      required: [id, visit_id, state, size, sha256, offset, problems]
      properties:
        id: {type: integer}
        visit_id: {type: integer}
        state: {type: string, enum: [receiving, ready, rejected]}
        size: {type: integer}
        sha256: {type: string}
        offset: {type: integer, description: 'Bytes the server holds; resume from here.'}
        filename: {type: string}
        then_queue: {type: [string, 'null']}
        problems: {type: array, items: {$ref: '#/components/schemas/Problem'}}
        session_id: {type: [integer, 'null']}
        max_chunk_bytes: {type: integer}
        created_at: {type: string}
        updated_at: {type: string}
    UploadAccepted:
      type: object
      required: [upload, session, job]
      properties:
        upload: {$ref: '#/components/schemas/Upload'}
        session: {$ref: '#/components/schemas/Session'}
        job:
          oneOf:
            - {$ref: '#/components/schemas/Job'}
            - {type: 'null'}
    Session:
      type: object
      required: [id, visit_id, bundle_sha256, bundle_size, frames, manifest, created_at]
      properties:
        id: {type: integer}
        visit_id: {type: integer}
        upload_id: {type: [integer, 'null']}
        bundle_sha256: {type: string}
        bundle_size: {type: integer}
        frames: {type: integer}
        manifest: {type: object, description: 'Summary of session.json: ids, sizes, marker, ground truth.'}
        created_at: {type: string}
    JobState:
      type: string
      enum: [queued, running, succeeded, failed, cancelled]
    Job:
      type: object
      required: [id, session_id, kind, params, state, progress, attempts, cancel_requested, error, created_at]
      properties:
        id: {type: integer}
        session_id: {type: integer}
        kind: {type: string}
        params: {type: object}
        state: {$ref: '#/components/schemas/JobState'}
        progress:
          type: object
          required: [stage, done, total]
          properties:
            stage: {type: string}
            done: {type: integer}
            total: {type: integer, description: '0 when unknown'}
        attempts: {type: integer}
        cancel_requested: {type: boolean}
        error: {type: [string, 'null']}
        created_at: {type: string}
        started_at: {type: [string, 'null']}
        finished_at: {type: [string, 'null']}
        updated_at: {type: string}
    Artifact:
      type: object
      required: [id, job_id, kind, name, media_type, size, sha256]
      properties:
        id: {type: integer}
        job_id: {type: integer}
        kind: {type: string, enum: [poses, report, volume, surface, skin_map, other]}
        name: {type: string}
        media_type: {type: string}
        size: {type: integer}
        sha256: {type: string}
        created_at: {type: string}
    SkinMap:
      type: object
      required: [id, visit_id, job_id, point_count]
      properties:
        id: {type: integer}
        visit_id: {type: integer}
        job_id: {type: integer}
        point_count: {type: integer}
        points_sha256: {type: string}
        descriptors_sha256: {type: string}
        keyframes: {}
        created_at: {type: string}
    VisitTransform:
      type: object
      required: [id, from_visit_id, to_visit_id, job_id, transform]
      properties:
        id: {type: integer}
        from_visit_id: {type: integer}
        to_visit_id: {type: integer}
        job_id: {type: integer}
        transform:
          description: 'T_to_from: maps coordinates in the from visit''s world frame (mm) into the to visit''s (the
            first mapped visit), 16 numbers row-major. A robust mean of A_i B_i^-1 over the frames relocalized,
            A_i the relocalized pose, B_i the session''s own pose; residual_mm is the RMS camera-centre disagreement.'
          type: array
          items: {type: number}
          minItems: 16
          maxItems: 16
        residual_mm: {type: [number, 'null']}
        created_at: {type: string}
    RealignmentTarget:
      type: object
      required: [id, visit_id, name, T_world_image]
      properties:
        id: {type: integer}
        visit_id: {type: integer}
        name: {type: string}
        T_world_image: {type: array, items: {type: number}, minItems: 16, maxItems: 16}
        camera_frame_sha256: {type: string}
        ultrasound_sha256: {type: string}
        created_at: {type: string}
    VisitTransformWithPoses:
      allOf:
        - {$ref: '#/components/schemas/VisitTransform'}
        - type: object
          properties:
            poses_artifact_id: {type: [integer, 'null'], description: first_visit_poses.json of the job (poses in the to visit's frame)}
