openapi: 3.1.0
info:
  title: fleetpick live order server
  version: 1.0.0
  summary: The HTTP/JSON API of `fleetpick serve`.
  description: |
    The order server of a robot-assisted picking site (WO2020/160219A1): the
    WMS submits orders, pickers fetch tasks and confirm picks, dashboards read
    robots, pickers, visits and KPIs and follow the live event stream, admins
    tune the dwell policy. docs/server.md describes the architecture.

    Conventions:
    - Every route but /healthz and /v1/openapi.yaml needs a bearer token
      (`Authorization: Bearer <token>`). Each token has a role; the roles
      that may call an operation are listed in `x-fleetpick-roles` (admin
      may call every operation). No token, or an unknown one, gives 401 with
      `WWW-Authenticate: Bearer`; a role not listed gives 403. A picker
      token may be bound to one picker (docs/server.md "Auth"): the
      /v1/pickers/{picker_id} operations give 403 for any other picker.
    - Request bodies are JSON (`Content-Type: application/json`, else 415),
      at most 1 MiB by default (else 413). They are validated completely
      before anything is applied; unknown members are errors.
    - Each operation takes only the query parameters it lists, each at most
      once: any other, or one given twice, is a 400 naming it (`in: query`,
      `parameter`) whose detail lists the ones the operation takes.
    - Every error is `application/problem+json` (RFC 9457, schema Problem):
      it names the bad field by JSON pointer (or the query, path or header
      parameter) and says what was expected; `errors` lists every bad field.
      Nothing is half-applied: a request that gets an error changed nothing.
    - Timestamps are RFC 3339 date-times with an offset; replies give them in
      UTC with milliseconds. They are on the site clock, which runs faster
      than the wall clock under `--speed`. Durations are integer
      milliseconds in members named `*_ms`.
    - Ids are non-negative integers below 2^32.
  license:
    name: see the repository
servers:
  - url: http://127.0.0.1:8080
    description: a local `fleetpick serve`
security:
  - bearer: []
tags:
  - name: wms
    description: Order intake and queries for the warehouse management system.
  - name: picker
    description: The picker's device.
  - name: site
    description: Robots, pickers, visits, KPIs and the event stream, for everyone.
  - name: admin
    description: Live changes to the site.
  - name: ops
    description: Health, metrics and this document.
  - name: screens
    description: |
      The browser screens (docs/ui.md): the live dashboard and the picker's
      screen. Each is one self-contained HTML page; the page itself is
      public and holds no site data: it asks for a token, keeps it in the
      tab's sessionStorage and sends it as a bearer header on every API call
      it makes (the event stream is read with fetch, not EventSource, so it
      carries the same header).

paths:
  /healthz:
    get:
      operationId: getHealth
      tags: [ops]
      summary: Liveness and readiness
      security: []
      x-fleetpick-roles: []
      responses:
        '200':
          description: The server and its site are working.
          content:
            application/json:
              schema:
                type: object
                required: [status]
                properties:
                  status: {const: ok}
        '400': {$ref: '#/components/responses/BadRequest'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /metrics:
    get:
      operationId: getMetrics
      tags: [ops]
      summary: Prometheus metrics
      description: |
        Text exposition format 0.0.4: fleetpick_http_requests_total{method,route,status},
        fleetpick_http_request_duration_seconds{method,route} (histogram),
        fleetpick_http_event_streams, fleetpick_http_undeclared_responses_total,
        and the site's own gauges.
      x-fleetpick-roles: [wms, picker, viewer, admin]
      responses:
        '200':
          description: The metrics.
          content:
            text/plain:
              schema: {type: string}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '500': {$ref: '#/components/responses/Internal'}

  /v1/openapi.yaml:
    get:
      operationId: getOpenApi
      tags: [ops]
      summary: This document
      security: []
      x-fleetpick-roles: []
      responses:
        '200':
          description: The OpenAPI document the server was built with.
          content:
            application/yaml:
              schema: {type: string}
        '400': {$ref: '#/components/responses/BadRequest'}
        '500': {$ref: '#/components/responses/Internal'}

  /:
    get:
      operationId: getDashboard
      tags: [screens]
      summary: The live dashboard (a viewer or admin token signs in)
      description: |
        Served with Cache-Control no-cache and an ETag: a browser revalidates
        on each load and gets 304 while the binary is the same. A
        Content-Security-Policy allows only the page's own inline script (by
        its hash) and connections to this origin. Unlike the API's routes, the
        screens take any query string (a bookmark's or a link's own tags).
      security: []
      x-fleetpick-roles: []
      parameters:
        - {name: If-None-Match, in: header, required: false, schema: {type: string}}
      responses:
        '200':
          description: The page.
          headers:
            ETag: {schema: {type: string}}
            Cache-Control: {schema: {type: string, const: no-cache}}
          content:
            text/html:
              schema: {type: string}
        '304':
          description: The browser's copy (its If-None-Match) is current.
        '500': {$ref: '#/components/responses/Internal'}

  /picker:
    get:
      operationId: getPickerScreen
      tags: [screens]
      summary: The picker's screen, for a phone or tablet (a picker token signs in)
      description: Cached and secured as the dashboard is.
      security: []
      x-fleetpick-roles: []
      parameters:
        - {name: If-None-Match, in: header, required: false, schema: {type: string}}
      responses:
        '200':
          description: The page.
          headers:
            ETag: {schema: {type: string}}
            Cache-Control: {schema: {type: string, const: no-cache}}
          content:
            text/html:
              schema: {type: string}
        '304':
          description: The browser's copy (its If-None-Match) is current.
        '500': {$ref: '#/components/responses/Internal'}

  /v1/layout:
    get:
      operationId: getLayout
      tags: [site]
      summary: The site's layout, for drawing it
      description: |
        Shelves, aisles, walls, obstacles, stations, fiducials and the
        occupancy grid in the site frame (metres, y up): the layout object of
        the report data (docs/report-data.md), which the dashboard's map
        draws.
      x-fleetpick-roles: [wms, picker, viewer, admin]
      responses:
        '200':
          description: The layout.
          content:
            application/json:
              schema:
                type: object
                required: [bounds, fiducials]
                properties:
                  name: {type: string}
                  bounds:
                    type: object
                    required: [min_x, min_y, max_x, max_y]
                    properties:
                      min_x: {type: number}
                      min_y: {type: number}
                      max_x: {type: number}
                      max_y: {type: number}
                  fiducials:
                    type: array
                    items:
                      type: object
                      required: [id, x, y]
                      properties:
                        id: {type: integer}
                        x: {type: number}
                        y: {type: number}
                additionalProperties: true
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '500': {$ref: '#/components/responses/Internal'}

  /v1/site:
    get:
      operationId: getSite
      tags: [site]
      summary: The site, its clock and its modes
      x-fleetpick-roles: [wms, picker, viewer, admin]
      responses:
        '200':
          description: The site.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Site'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '500': {$ref: '#/components/responses/Internal'}

  /v1/me:
    get:
      operationId: getCaller
      tags: [site]
      summary: Who the token is, and the picker it is bound to
      description: |
        The token's configured name (never the token) and role. A picker
        token bound to one picker (`picker: P07` in the tokens file, or the
        role `picker@P07`) may act only for that picker; `picker` names it,
        so a tablet can offer that picker alone at log in. Null for every
        other token, which acts for any picker its role allows.
      x-fleetpick-roles: [wms, picker, viewer, admin]
      responses:
        '200':
          description: The caller.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Caller'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '500': {$ref: '#/components/responses/Internal'}

  /v1/orders:
    get:
      operationId: listOrders
      tags: [wms]
      summary: The orders by ascending id, a page at a time; or every change since a revision
      description: |
        Each order as getOrder gives it at the moment the page is built: the
        controller's live state where it holds the order, else the store's.

        **The change feed** (`changed_after`) is how a WMS keeps its copy of
        the orders in step without missing anything, across its own
        restarts, the server's, and lost event streams. Every committed
        change of an order (its submission, assignment, each pick or short,
        packing, cancellation, priority, due time, a restart's return to the
        queue) gives the order the next store *revision*. The feed lists the
        orders whose revision is above `changed_after`, by ascending
        revision, and `next_changed_after` is the revision to ask from next
        (the last one the page read; the one asked when nothing changed).
        With `state`, the cursor also passes the changes of orders in other
        states that the page read past: a page that ends short of `limit`
        ends at the newest change, so the next poll reads only what changed
        since, however rarely an order enters the state.
        Start at 0 (every order once), then poll with the cursor: an order
        shows again after each change, with its state at the time of the
        page, which may be newer than the change (the store follows the
        controller). Revisions rise in commit order, so nothing committed
        below the cursor can appear later. An order changed twice while one
        page was read is on it once, at its later revision. A line's
        `line_id` is not stored, so its changes are not in the feed: a
        restart gives open lines new ids, and releasing a held order gives
        its lines their first. Key lines by their index (stable), and take
        line ids from the picker API's tasks. `picking` (a picker at the robot)
        is not a stored change: with `state=picking` the feed lists an order
        only if it is picking when its row is read. `changed_after` goes
        with `state` and `limit`, not with `after` or `external_id` (400).

        **The listing** (without `changed_after`):
        Pages follow ids (dense, in acknowledgement order), so new orders
        only ever add to the end: pass `next_after` as `after` for the next
        page until it is null. No order shows on two pages, but a listing
        is not a snapshot of the site: with `state`, an order that entered
        the state after its page was built is not listed, and a listed one
        may have moved on since; a client that must see every order reads
        without `state` and filters itself. A full page with `next_after`
        set may be followed by an empty one. A misspelt parameter
        (`?stat=queued`) is a 400, as on every route, not a list of every
        order.
      x-fleetpick-roles: [wms, picker, viewer, admin]
      parameters:
        - name: state
          in: query
          description: Only orders in this state (as the `state` member shows it).
          schema: {$ref: '#/components/schemas/OrderState'}
        - name: after
          in: query
          description: Only orders with a greater id; absent, from the first order.
          schema: {$ref: '#/components/schemas/Id'}
        - name: external_id
          in: query
          description: >-
            Only the order submitted under this external_id (the WMS's own order number):
            a page of at most one order, empty if there is none (or it fails `state` or
            `after`), never a 404. How a WMS that lost an acknowledgement finds its order.
          schema: {$ref: '#/components/schemas/Text'}
          example: SO-10023
        - name: changed_after
          in: query
          description: >-
            The change feed: only orders changed after this store revision, by ascending
            revision. 0 lists every order once; then pass each page's `next_changed_after`.
          schema: {type: integer, format: int64, minimum: 0}
          example: 0
        - name: limit
          in: query
          schema: {type: integer, minimum: 1, maximum: 500, default: 100}
      responses:
        '200':
          description: One page of orders.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/OrderPage'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}
    post:
      operationId: submitOrder
      tags: [wms]
      summary: Submit one order
      description: |
        Acknowledged (201) only once the order is durable. A resubmission
        with the same Idempotency-Key returns the original order with
        created = false (200) and creates nothing. An external_id already
        submitted under another key is a conflict (409).
      x-fleetpick-roles: [wms, admin]
      parameters:
        - $ref: '#/components/parameters/IdempotencyKey'
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/NewOrder'}
            example:
              external_id: SO-10023
              priority: 1
              due: '2025-06-01T17:00:00Z'
              lines:
                - {sku: SKU000017, quantity: 2}
                - {sku: SKU000342, quantity: 1}
      responses:
        '200':
          description: Submitted before under this key; nothing was created.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/SubmittedOrder'}
        '201':
          description: Created and durable.
          headers:
            Location:
              description: /v1/orders/{order_id}
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/SubmittedOrder'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '422': {$ref: '#/components/responses/UnknownSku'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /v1/order-batches:
    post:
      operationId: submitOrderBatch
      tags: [wms]
      summary: Submit a batch of orders, all or nothing
      description: |
        Like submitOrder for up to 1000 orders in one transaction: one bad
        order (pointer /orders/i/...) creates none. 201 if any order was
        created now, 200 if the key was seen before.
      x-fleetpick-roles: [wms, admin]
      parameters:
        - $ref: '#/components/parameters/IdempotencyKey'
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [orders]
              properties:
                orders:
                  type: array
                  minItems: 1
                  maxItems: 1000
                  description: external_id unique within the batch.
                  items: {$ref: '#/components/schemas/NewOrder'}
      responses:
        '200':
          description: Submitted before under this key; nothing was created.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/SubmittedBatch'}
        '201':
          description: Created and durable.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/SubmittedBatch'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '422': {$ref: '#/components/responses/UnknownSku'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /v1/orders/{order_id}:
    parameters:
      - $ref: '#/components/parameters/OrderId'
    get:
      operationId: getOrder
      tags: [wms]
      summary: An order and the state of each line
      x-fleetpick-roles: [wms, picker, viewer, admin]
      responses:
        '200':
          description: The order.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Order'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}
    patch:
      operationId: updateOrder
      tags: [wms]
      summary: Change an order's priority or due time
      description: due null removes the due time. 409 once packed or cancelled.
      x-fleetpick-roles: [wms, admin]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              minProperties: 1
              properties:
                priority: {$ref: '#/components/schemas/Priority'}
                due:
                  oneOf:
                    - {type: string, format: date-time}
                    - {type: 'null'}
      responses:
        '200':
          description: The order as changed.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Order'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /v1/orders/{order_id}/cancel:
    parameters:
      - $ref: '#/components/parameters/OrderId'
    post:
      operationId: cancelOrder
      tags: [wms]
      summary: Cancel an order that has not started, or one whose robot is out of service
      description: >-
        A queued order that no robot holds is cancelled. So is an order held by a
        robot that is out of service (offline, or taken out for a charge): on
        board with a unit in its totes, or, after a restart, waiting for the
        robot that holds units of it. A robot that never comes back then holds
        no order for ever; the units already in its totes are the site's to put
        away, and the order's lines keep what was picked. 409 while the order is
        on (or waits for) a robot in service, and when packed or cancelled
        already. The order_state event says the state it left and its short
        lines.
      x-fleetpick-roles: [wms, admin]
      responses:
        '200':
          description: The cancelled order.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Order'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /v1/pickers/{picker_id}/session:
    parameters:
      - $ref: '#/components/parameters/PickerId'
    post:
      operationId: logIn
      tags: [picker]
      summary: Log a picker in to a zone
      description: An empty body (or zone null) logs in to the whole site. 409 if logged in already.
      x-fleetpick-roles: [picker, admin]
      requestBody:
        required: false
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              properties:
                zone: {$ref: '#/components/schemas/NullableId'}
      responses:
        '201':
          description: The new session.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/PickerSession'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}
    delete:
      operationId: logOut
      tags: [picker]
      summary: Log a picker out
      x-fleetpick-roles: [picker, admin]
      responses:
        '204':
          description: Logged out.
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /v1/pickers/{picker_id}/task:
    parameters:
      - $ref: '#/components/parameters/PickerId'
    get:
      operationId: getTask
      tags: [picker]
      summary: The picker's next task
      description: |
        Which robot to go to, where it is and what to pick into it; or none,
        with where robots wait. Asking again returns the same task until its
        lines are confirmed or reported short. 409 if not logged in.
      x-fleetpick-roles: [picker, admin]
      responses:
        '200':
          description: A task, or none.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/NextTask'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /v1/pickers/{picker_id}/picks:
    parameters:
      - $ref: '#/components/parameters/PickerId'
    post:
      operationId: confirmPick
      tags: [picker]
      summary: Confirm a pick with what was scanned
      description: |
        bin, sku and quantity must match the line's task (quantity: all that
        is still to pick; fewer is a short report). A mismatch is refused
        (422, type urn:fleetpick:problem:mismatch) naming the field and the
        expected value; a SKU the site does not hold is 422 unknown-sku; a
        line not in this picker's task is 403; one already done is 409.
      x-fleetpick-roles: [picker, admin]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [line_id, bin, sku, quantity]
              properties:
                line_id: {$ref: '#/components/schemas/Id'}
                bin: {$ref: '#/components/schemas/Text'}
                sku: {$ref: '#/components/schemas/Text'}
                quantity: {$ref: '#/components/schemas/Quantity'}
      responses:
        '200':
          description: Confirmed.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/PickReceipt'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '422': {$ref: '#/components/responses/Mismatch'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /v1/pickers/{picker_id}/shorts:
    parameters:
      - $ref: '#/components/parameters/PickerId'
    post:
      operationId: reportShort
      tags: [picker]
      summary: Report a short pick
      description: The line is marked short with what was picked, and its order goes on without the rest.
      x-fleetpick-roles: [picker, admin]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [line_id, reason]
              properties:
                line_id: {$ref: '#/components/schemas/Id'}
                picked_quantity:
                  type: integer
                  minimum: 0
                  maximum: 99999
                  default: 0
                  description: Below the line's quantity (else 400).
                reason: {type: string, minLength: 1, maxLength: 200}
      responses:
        '200':
          description: Recorded.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/PickReceipt'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /v1/robots:
    get:
      operationId: listRobots
      tags: [site]
      summary: Every robot
      x-fleetpick-roles: [wms, picker, viewer, admin]
      responses:
        '200':
          description: The robots.
          content:
            application/json:
              schema:
                type: object
                required: [robots]
                properties:
                  robots:
                    type: array
                    items: {$ref: '#/components/schemas/Robot'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '500': {$ref: '#/components/responses/Internal'}

  /v1/robots/{robot_id}:
    parameters:
      - $ref: '#/components/parameters/RobotId'
    get:
      operationId: getRobot
      tags: [site]
      summary: One robot
      x-fleetpick-roles: [wms, picker, viewer, admin]
      responses:
        '200':
          description: The robot.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Robot'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /v1/robots/{robot_id}/pause:
    parameters:
      - $ref: '#/components/parameters/RobotId'
    post:
      operationId: pauseRobot
      tags: [admin]
      summary: Pause a robot
      description: |
        It finishes its current move and takes no new stop; its state is
        `paused` until resumed. Pausing a paused robot is not an error. 409,
        with the fleet's message, when its fleet cannot pause it (the robot
        is offline or out of service).
      x-fleetpick-roles: [admin]
      responses:
        '200':
          description: The robot.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Robot'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /v1/robots/{robot_id}/resume:
    parameters:
      - $ref: '#/components/parameters/RobotId'
    post:
      operationId: resumeRobot
      tags: [admin]
      summary: Resume a paused robot
      description: |
        It takes stops again. Resuming a robot that is not paused is not an
        error. 409, with the fleet's message, when its fleet cannot resume it
        (the robot is offline or out of service).
      x-fleetpick-roles: [admin]
      responses:
        '200':
          description: The robot.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Robot'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /v1/pickers:
    get:
      operationId: listPickers
      tags: [site]
      summary: Every picker
      x-fleetpick-roles: [wms, picker, viewer, admin]
      responses:
        '200':
          description: The pickers.
          content:
            application/json:
              schema:
                type: object
                required: [pickers]
                properties:
                  pickers:
                    type: array
                    items: {$ref: '#/components/schemas/Picker'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '500': {$ref: '#/components/responses/Internal'}

  /v1/pickers/{picker_id}:
    parameters:
      - $ref: '#/components/parameters/PickerId'
    get:
      operationId: getPicker
      tags: [site]
      summary: One picker
      x-fleetpick-roles: [wms, picker, viewer, admin]
      responses:
        '200':
          description: The picker.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Picker'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /v1/pickers/{picker_id}/zone:
    parameters:
      - $ref: '#/components/parameters/PickerId'
    put:
      operationId: setPickerZone
      tags: [admin]
      summary: Move a picker to a zone
      description: |
        zone null is the whole site; a zone the site lacks is 400. A site
        whose pickers are simulated (the twin) keeps the scenario's zones:
        409. A picker logged in moves to the new zone at once if idle (and
        may be sent to a robot waiting there); a busy one finishes its task
        and takes its next in the new zone. One logged out keeps the zone for its
        next log in, where its tablet offers it (the person may choose
        another). Every change is in the audit log.
      x-fleetpick-roles: [admin]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [zone]
              properties:
                zone: {$ref: '#/components/schemas/NullableId'}
      responses:
        '200':
          description: The picker.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Picker'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /v1/visits:
    get:
      operationId: listVisits
      tags: [site]
      summary: Recent robot visits to stops, newest first
      x-fleetpick-roles: [wms, picker, viewer, admin]
      parameters:
        - name: limit
          in: query
          schema: {type: integer, minimum: 1, maximum: 1000, default: 100}
        - name: robot
          in: query
          description: Only this robot's visits (404 if there is no such robot).
          schema: {$ref: '#/components/schemas/Id'}
      responses:
        '200':
          description: The visits.
          content:
            application/json:
              schema:
                type: object
                required: [visits]
                properties:
                  visits:
                    type: array
                    items: {$ref: '#/components/schemas/Visit'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /v1/kpis:
    get:
      operationId: getKpis
      tags: [site]
      summary: Key figures over the last 15 minutes
      x-fleetpick-roles: [wms, picker, viewer, admin]
      responses:
        '200':
          description: The KPIs.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Kpis'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '500': {$ref: '#/components/responses/Internal'}

  /v1/kpis/history:
    get:
      operationId: getKpiHistory
      tags: [site]
      summary: The key figures of the last hour, a point per 5 s of site time
      description: |
        Sampled with the snapshots since the server started (empty at first,
        and again after a restart), oldest first: what a dashboard opened
        now draws its sparklines from before its event stream adds to them.
      x-fleetpick-roles: [wms, picker, viewer, admin]
      responses:
        '200':
          description: The samples.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/KpiHistory'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '500': {$ref: '#/components/responses/Internal'}

  /v1/settings/dwell:
    get:
      operationId: getDwellSettings
      tags: [site]
      summary: The dwell policy's live settings
      x-fleetpick-roles: [wms, picker, viewer, admin]
      responses:
        '200':
          description: The settings.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/DwellSettings'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '500': {$ref: '#/components/responses/Internal'}
    patch:
      operationId: updateDwellSettings
      tags: [admin]
      summary: Change the maximum dwell or the skip rule, live
      description: Robots already dwelling are asked by the new settings from their next question on.
      x-fleetpick-roles: [admin]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              minProperties: 1
              properties:
                skipping_enabled: {type: boolean}
                max_dwell_ms: {type: integer, minimum: 1000, maximum: 3600000}
                rule: {$ref: '#/components/schemas/SkipRule'}
      responses:
        '200':
          description: The settings now in force.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/DwellSettings'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

  /v1/events:
    get:
      operationId: streamEvents
      tags: [site]
      summary: The live event stream (server-sent events)
      description: |
        A text/event-stream. Each event has `id` (its sequence number),
        `event` (its type, below) and `data` (one JSON object, the schema
        named after the type: SkipEvent for skip, and so on). A comment line
        comes every 15 s without events. A subscriber that falls behind
        loses its oldest events rather than slowing the site: it then gets
        an event `dropped` (DroppedEvent, reason `slow`) before the next
        one, and should rebuild its state from the next snapshot. At most a
        few streams are served at once (16 by default, --event-streams); more get 503 with
        Retry-After.

        Resume: a client that reconnects with the id of the last event it
        received (the `Last-Event-ID` header, which a browser EventSource
        sends by itself, or the `last_event_id` parameter) first gets every
        event after it that the server still keeps and `types` selects, in
        order, then live events, with none lost or repeated in between. The
        server keeps the most recent events (4096, and at most 8 MiB of
        their data). When events after the id are no longer kept, a
        `dropped` event with reason `expired` comes first; when the id is
        from before the server restarted (each run's ids start above every
        earlier run's: the start time in ms times 1024), one with reason
        `restarted`, then every event the new run still keeps; when the id
        is ahead of the server's latest (made up), one with reason
        `unknown_id`. After `restarted` or `unknown_id` the client should
        rebuild its state. Every notice carries an `id` (the last event it
        accounts for), so that resuming from it does not repeat it. Ids are
        integers below 2^53, exact in JavaScript.
      x-fleetpick-roles: [wms, picker, viewer, admin]
      parameters:
        - name: types
          in: query
          description: Comma-separated event types to receive (default all); the replay too.
          schema:
            type: string
            examples: ['skip,pick_confirmed']
        - name: last_event_id
          in: query
          description: >-
            As the Last-Event-ID header, for clients that cannot set headers.
            Given with the header, the two must be equal. Empty: no resume.
          schema:
            type: string
            pattern: '^[0-9]*$'
            examples: ['1024']
        - name: Last-Event-ID
          in: header
          required: false
          description: >-
            The id (a decimal integer below 2^64) of the last event this
            client received; the stream resumes after it. Empty: no resume.
            Anything else is refused with 400.
          schema:
            type: string
            pattern: '^[0-9]*$'
            examples: ['1024']
      responses:
        '200':
          description: The stream; it ends when the server stops.
          content:
            text/event-stream:
              schema:
                type: string
                description: |
                  Event types and their data: snapshot (SnapshotEvent),
                  assignment (AssignmentEvent), dispatch (DispatchEvent),
                  skip (SkipEvent), pick_confirmed (PickConfirmedEvent),
                  short_reported (ShortReportedEvent), robot_state
                  (RobotStateEvent), order_state (OrderStateEvent), fleet
                  (FleetEvent: the snapshot in compact columns, for
                  dashboards) and dropped (DroppedEvent).
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}

components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: A token from the token file, FLEETPICK_TOKENS, or the file a first run generates.

  parameters:
    OrderId:
      name: order_id
      in: path
      required: true
      schema: {$ref: '#/components/schemas/Id'}
    PickerId:
      name: picker_id
      in: path
      required: true
      schema: {$ref: '#/components/schemas/Id'}
    RobotId:
      name: robot_id
      in: path
      required: true
      schema: {$ref: '#/components/schemas/Id'}
    IdempotencyKey:
      name: Idempotency-Key
      in: header
      required: true
      description: Names the submission; a retry with the same key creates nothing twice. Exactly one such header (two are a 400).
      schema: {type: string, minLength: 1, maxLength: 200, pattern: '^[!-~]+$'}

  responses:
    BadRequest:
      description: >-
        Malformed JSON, a wrong type, a missing or unknown member, a bad
        parameter, or a query parameter the operation does not take (or one
        given twice).
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
          example:
            type: urn:fleetpick:problem:invalid-request
            title: Invalid request
            status: 400
            detail: '/lines/0/quantity: expected an integer in 1..100000, got 0'
            instance: /v1/orders
            pointer: /lines/0/quantity
            expected: integer in 1..100000
            errors:
              - pointer: /lines/0/quantity
                detail: '/lines/0/quantity: expected an integer in 1..100000, got 0'
                expected: an integer in 1..100000
    Unauthorized:
      description: No bearer token, or one the server does not know.
      headers:
        WWW-Authenticate:
          schema: {type: string}
          description: Bearer realm="fleetpick"
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    Forbidden:
      description: The token's role may not call this operation, or not on this entity (a picker token bound to one picker, on any other picker).
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    NotFound:
      description: No entity with that id.
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    Conflict:
      description: The entity's state does not allow it (e.g. cancel a started order, an external_id under another key).
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    PayloadTooLarge:
      description: The body is over the server's limit (1 MiB by default).
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    UnsupportedMediaType:
      description: A body that is not application/json.
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    UnknownSku:
      description: A SKU the site's slotting does not hold (type urn:fleetpick:problem:unknown-sku).
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    Mismatch:
      description: The scan does not match the task (type urn:fleetpick:problem:mismatch), or an unknown SKU.
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
          example:
            type: urn:fleetpick:problem:mismatch
            title: Scan does not match the task
            status: 422
            detail: 'scanned SKU SKU000018, but line 41 is SKU000017'
            instance: /v1/pickers/3/picks
            pointer: /sku
            expected: SKU000017
            errors:
              - pointer: /sku
                detail: 'scanned SKU SKU000018, but line 41 is SKU000017'
                expected: SKU000017
    Internal:
      description: A fault in the server; the detail is logged, not sent.
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    Unavailable:
      description: The site cannot serve now (store down, shutting down, no event stream slot).
      headers:
        Retry-After:
          schema: {type: integer}
          description: Seconds, when known.
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}

  schemas:
    Id:
      type: integer
      minimum: 0
      maximum: 4294967295
    NullableId:
      oneOf:
        - {$ref: '#/components/schemas/Id'}
        - {type: 'null'}
    Text:
      type: string
      minLength: 1
      maxLength: 100
      description: >-
        No control characters (C0, DEL or C1). An identifier (external_id,
        sku, bin) has no leading or trailing space: it is compared byte for
        byte, so a padded one would be another order or SKU.
    Quantity:
      type: integer
      minimum: 1
      maximum: 100000
    Priority:
      type: integer
      minimum: -1000000
      maximum: 1000000
      description: Higher first.
    Timestamp:
      type: string
      format: date-time
    NullableTimestamp:
      oneOf:
        - {$ref: '#/components/schemas/Timestamp'}
        - {type: 'null'}
    SkipRule:
      type: string
      description: |
        The dwell policy's next-item rule (docs/dwell-policy.md); replies use
        the first spelling, ratio, of picker_robot_ratio.
      enum: [next_in_sequence, population, density, ratio, picker_robot_ratio, active_locations,
             weighted, population_then_ratio, robot_population, operator_population, literal_ratio,
             expected_gain]

    Problem:
      type: object
      description: RFC 9457 problem details, with where the fault is and what was expected.
      required: [type, title, status, detail, instance]
      properties:
        type:
          type: string
          description: urn:fleetpick:problem:<slug>
          examples: [urn:fleetpick:problem:invalid-request]
        title: {type: string}
        status: {type: integer}
        detail: {type: string, description: For a person; names the field and what was wrong.}
        instance: {type: string, description: The request path.}
        pointer: {type: string, description: 'JSON pointer (RFC 6901) to the first bad member of the body ("" is the body).'}
        parameter: {type: string, description: 'The first bad query, path or header parameter.'}
        in: {type: string, enum: [query, path, header]}
        expected: {type: string, description: What would have been accepted.}
        errors:
          type: array
          description: Every bad field found (up to 50).
          items: {$ref: '#/components/schemas/FieldProblem'}
    FieldProblem:
      type: object
      required: [detail, expected]
      properties:
        pointer: {type: string}
        parameter: {type: string}
        in: {type: string, enum: [query, path, header]}
        detail: {type: string}
        expected: {type: string}

    Site:
      type: object
      required: [name, now, started_at, speed, robots, pickers, zones, robots_mode, pickers_mode]
      properties:
        name: {type: string}
        now: {$ref: '#/components/schemas/Timestamp'}
        started_at:
          $ref: '#/components/schemas/Timestamp'
          description: When site time 0 was, on the site clock; WMS release times count from it.
        speed: {type: number, description: Site clock rate relative to the wall clock.}
        robots: {type: integer}
        pickers: {type: integer}
        zones:
          type: array
          items: {$ref: '#/components/schemas/Id'}
        robots_mode: {type: string, enum: [sim, vda5050, scripted]}
        pickers_mode: {type: string, enum: [sim, people]}

    Caller:
      type: object
      required: [name, role, picker]
      properties:
        name: {type: string, description: The token's configured name.}
        role: {type: string, enum: [wms, picker, viewer, admin]}
        picker:
          description: The picker a bound picker token acts for; null when unbound.
          oneOf:
            - type: object
              required: [picker_id, label]
              properties:
                picker_id: {$ref: '#/components/schemas/Id'}
                label: {type: string}
            - {type: 'null'}

    NewOrder:
      type: object
      additionalProperties: false
      required: [external_id, lines]
      properties:
        external_id:
          allOf: [{$ref: '#/components/schemas/Text'}]
          description: The WMS's order number, unique per site.
        priority: {$ref: '#/components/schemas/Priority'}
        due:
          oneOf:
            - {$ref: '#/components/schemas/Timestamp'}
            - {type: 'null'}
        release_at:
          description: |
            Not before this site time: the order is stored (and acknowledged)
            now, held as queued, and handed to the order server at this time.
            Absent, null or past: at once. Survives a restart.
          oneOf:
            - {$ref: '#/components/schemas/Timestamp'}
            - {type: 'null'}
        lines:
          type: array
          minItems: 1
          maxItems: 1000
          items:
            type: object
            additionalProperties: false
            required: [sku, quantity]
            properties:
              sku: {$ref: '#/components/schemas/Text'}
              quantity: {$ref: '#/components/schemas/Quantity'}
              function:
                type: string
                enum: [pick, place, maintenance]
                default: pick
    SubmittedOrder:
      type: object
      required: [order_id, external_id, created]
      properties:
        order_id: {$ref: '#/components/schemas/Id'}
        external_id: {type: string}
        created: {type: boolean, description: false if it existed before this call.}
    SubmittedBatch:
      type: object
      required: [orders]
      properties:
        orders:
          type: array
          description: In request order.
          items: {$ref: '#/components/schemas/SubmittedOrder'}

    OrderState:
      type: string
      enum: [queued, assigned, picking, picked, packed, cancelled]
    LineState:
      type: string
      description: >-
        cancelled: a line of a cancelled order that was never picked (one
        picked before the cancel stays picked: its units were unloaded at
        packing).
      enum: [queued, assigned, picking, picked, short, packed, cancelled]
    Order:
      type: object
      required: [order_id, external_id, priority, due, state, robot_id, received_at, release_at, packed_at, lines_short, units_short, lines]
      properties:
        order_id: {$ref: '#/components/schemas/Id'}
        external_id: {type: string}
        priority: {type: integer}
        due:
          description: As submitted (or last changed), also when it lies before the server's start (the order is late from its start).
          allOf: [{$ref: '#/components/schemas/NullableTimestamp'}]
        state: {$ref: '#/components/schemas/OrderState'}
        robot_id: {$ref: '#/components/schemas/NullableId'}
        received_at: {$ref: '#/components/schemas/Timestamp'}
        release_at:
          description: The release time the order was submitted with (held as queued until then); null if none.
          allOf: [{$ref: '#/components/schemas/NullableTimestamp'}]
        packed_at: {$ref: '#/components/schemas/NullableTimestamp'}
        lines_short:
          type: integer
          minimum: 0
          description: >-
            Lines reported short so far. A packed order with lines_short > 0 shipped short:
            its robot unloaded without them.
        units_short: {type: integer, minimum: 0, description: The units those lines lacked.}
        lines:
          type: array
          items:
            type: object
            required: [line_id, sku, quantity, function, state, picked_quantity, short_reason]
            properties:
              line_id:
                allOf: [{$ref: '#/components/schemas/NullableId'}]
                description: |
                  The line's id on the live site (the picker API's line_id):
                  null while the line is not there (its order held until
                  its release_at, or the line done before the server's last
                  start). A restart gives the open lines new ids; lines are
                  in submitted order, so their index is stable.
              sku: {type: string}
              quantity: {type: integer}
              function: {type: string, enum: [pick, place, maintenance]}
              state: {$ref: '#/components/schemas/LineState'}
              picked_quantity: {type: integer}
              short_reason: {type: ['string', 'null']}

    OrderPage:
      type: object
      required: [orders, next_after]
      properties:
        orders:
          type: array
          description: By ascending order_id (with `changed_after`, by ascending revision); at most `limit`.
          items: {$ref: '#/components/schemas/Order'}
        next_after:
          description: >-
            The last order's id when more orders may follow (pass it as `after`); null at the
            end, and always null in the change feed.
          allOf: [{$ref: '#/components/schemas/NullableId'}]
        next_changed_after:
          type: integer
          format: int64
          minimum: 0
          description: >-
            Only in the change feed (`changed_after` given), always there: the revision to pass
            as `changed_after` next. A page shorter than `limit` has read every change so far.

    Location:
      type: object
      description: A robot stop (fiducial) with its pose in the site frame (m, rad) and shelf address.
      required: [fiducial, aisle, bay, side, pose]
      properties:
        fiducial: {$ref: '#/components/schemas/Id'}
        aisle: {type: integer, description: 0 when not in an aisle.}
        bay: {type: integer, description: 0 when not at a bay.}
        side: {type: string, enum: [left, right, '']}
        pose: {$ref: '#/components/schemas/Pose'}
    Pose:
      type: object
      required: [x, y, theta]
      properties:
        x: {type: number}
        y: {type: number}
        theta: {type: number}

    PickerSession:
      type: object
      required: [picker_id, label, zone, since]
      properties:
        picker_id: {$ref: '#/components/schemas/Id'}
        label: {type: string}
        zone: {$ref: '#/components/schemas/NullableId'}
        since: {$ref: '#/components/schemas/Timestamp'}
    NextTask:
      oneOf:
        - type: object
          required: [status, task]
          properties:
            status: {const: task}
            task: {$ref: '#/components/schemas/PickTask'}
        - type: object
          required: [status, reason, waiting]
          properties:
            status: {const: none}
            reason: {type: string}
            waiting:
              type: array
              description: Where robots wait now (possibly outside the picker's zone).
              items:
                type: object
                required: [robot_id, robot_label, location, waiting_since]
                properties:
                  robot_id: {$ref: '#/components/schemas/Id'}
                  robot_label: {type: string}
                  location: {$ref: '#/components/schemas/Location'}
                  waiting_since: {$ref: '#/components/schemas/Timestamp'}
    PickTask:
      type: object
      required: [robot_id, robot_label, location, walk_m, lines]
      properties:
        robot_id: {$ref: '#/components/schemas/Id'}
        robot_label: {type: string, description: As printed on the robot.}
        location: {$ref: '#/components/schemas/Location'}
        walk_m: {type: number, description: Walking distance from the picker's position estimate.}
        lines:
          type: array
          minItems: 1
          description: Every line of the robot's orders at this stop.
          items:
            type: object
            required: [line_id, order_id, external_order_id, bin, sku, description, quantity]
            properties:
              line_id: {$ref: '#/components/schemas/Id'}
              order_id: {$ref: '#/components/schemas/Id'}
              external_order_id: {type: string}
              bin: {type: string, description: 'Bin location code, e.g. L01001A.'}
              sku: {type: string}
              description: {type: string, maxLength: 256, description: "The item as the site's slotting.csv describes the SKU (its `description` column); empty when the site has none."}
              quantity: {type: integer, description: Still to pick.}
    PickReceipt:
      type: object
      required: [line_id, line_state, order_id, order_state, lines_left_at_stop]
      properties:
        line_id: {$ref: '#/components/schemas/Id'}
        line_state: {$ref: '#/components/schemas/LineState'}
        order_id: {$ref: '#/components/schemas/Id'}
        order_state: {$ref: '#/components/schemas/OrderState'}
        lines_left_at_stop: {type: integer}

    Robot:
      type: object
      required: [robot_id, label, state, pose, current_stop, dwell_started_at, orders, stops_left, cancelled_aboard, paused, pause_requested, vehicle]
      properties:
        robot_id: {$ref: '#/components/schemas/Id'}
        label: {type: string}
        state:
          type: string
          description: |
            charging: on its way to a charger, queued at one or charging (a
            simulated fleet with charging.enabled; a vehicle whose
            batteryState says charging while it has no work). paused wins
            over every state but offline.
          enum: [idle, inducting, driving, waiting, picking, packing, paused, offline, charging]
        pose: {$ref: '#/components/schemas/Pose'}
        current_stop:
          oneOf:
            - {$ref: '#/components/schemas/Location'}
            - {type: 'null'}
        dwell_started_at: {$ref: '#/components/schemas/NullableTimestamp'}
        orders:
          type: array
          items: {$ref: '#/components/schemas/Id'}
        stops_left: {type: integer}
        cancelled_aboard:
          type: array
          items: {$ref: '#/components/schemas/Id'}
          description: >-
            Orders cancelled while the robot was out of service with units of them in its
            totes: those units are still aboard. Back in service it takes them to packing (at
            once if it has no other order, on board or queued for it by a restart) and they are
            unloaded there with its order set; the
            audit log records each (action unload_cancelled).
        paused:
          type: boolean
          description: >-
            The robot is paused: the server asked for it (pause_requested), or the vehicle
            reports itself paused (vehicle.paused, e.g. its own pause button). POST .../resume
            resumes either kind.
        pause_requested:
          type: boolean
          description: The server paused it (POST /v1/robots/{robot_id}/pause) and has not resumed it.
        vehicle:
          description: What a real vehicle reports of itself (robots_mode vda5050); null for simulated robots.
          oneOf:
            - {$ref: '#/components/schemas/VehicleLink'}
            - {type: 'null'}
    VehicleLink:
      type: object
      required: [serial, connection, in_service, out_reason, battery_percent, charging, driving, paused, warnings, fatal, last_heard_at]
      properties:
        serial: {type: string}
        connection: {type: string, enum: [online, offline, connection_broken, not_seen]}
        in_service: {type: boolean}
        out_reason: {type: string}
        battery_percent:
          oneOf:
            - {type: number}
            - {type: 'null'}
        charging: {type: boolean}
        driving: {type: boolean}
        paused: {type: boolean}
        warnings: {type: array, items: {type: string}}
        fatal: {type: array, items: {type: string}}
        last_heard_at: {$ref: '#/components/schemas/NullableTimestamp'}
    Picker:
      type: object
      required: [picker_id, label, state, zone, position, heading_to, station]
      properties:
        picker_id: {$ref: '#/components/schemas/Id'}
        label: {type: string}
        state:
          type: string
          enum: [logged_out, idle, walking, picking, at_station]
          description: |
            at_station: a staffed station's picker on station duty (simulated
            pickers, induction.staff / packing.staff), walking to its station
            or there; `station` names it. The order server sends it no robot
            meanwhile.
        zone:
          description: |
            The zone it picks in; null is the whole site. A person logged
            out (--pickers people): the zone its tablet offers at the next
            log in, the last it picked in or a supervisor's change since
            (setPickerZone); kept over a restart.
          allOf: [{$ref: '#/components/schemas/NullableId'}]
        position:
          description: An estimate on a live site (docs/server.md); source says how it is known.
          oneOf:
            - type: object
              required: [x, y, source, at]
              properties:
                x: {type: number}
                y: {type: number}
                source: {type: string, enum: [exact, feed, last_pick, dispatch]}
                at: {$ref: '#/components/schemas/Timestamp'}
            - {type: 'null'}
        heading_to:
          allOf: [{$ref: '#/components/schemas/NullableId'}]
          description: The robot the picker was sent to.
        station:
          type: [string, 'null']
          description: The station's name (layout) when state is at_station, else null.
    Visit:
      type: object
      required: [robot_id, robot_label, location, arrived_at, left_at, dwell_ms, picker_id, outcome, units]
      properties:
        robot_id: {$ref: '#/components/schemas/Id'}
        robot_label: {type: string}
        location: {$ref: '#/components/schemas/Location'}
        arrived_at: {$ref: '#/components/schemas/Timestamp'}
        left_at: {$ref: '#/components/schemas/NullableTimestamp'}
        dwell_ms: {type: integer, description: 'Until served, skipped, or now.'}
        picker_id: {$ref: '#/components/schemas/NullableId'}
        outcome:
          type: string
          enum: [in_progress, picked, skipped]
          description: |
            in_progress: the robot is still at the stop, waiting or being
            picked (left_at null, units 0 until the pick is done).
        units: {type: integer}
    Kpis:
      type: object
      required: [at, window_ms, units_per_hour, units_per_picker_hour, dwell_mean_ms, dwell_p95_ms,
                 skips_per_hour, robots_waiting, backlog_orders, late_orders]
      properties:
        at: {$ref: '#/components/schemas/Timestamp'}
        window_ms: {type: integer, description: The trailing window (15 min).}
        units_per_hour: {type: number}
        units_per_picker_hour: {type: number}
        dwell_mean_ms: {type: integer}
        dwell_p95_ms: {type: integer}
        skips_per_hour: {type: number}
        robots_waiting: {type: integer}
        backlog_orders: {type: integer, description: 'Acknowledged, not yet on a robot.'}
        late_orders: {type: integer, description: 'Open orders past their due time: neither packed nor cancelled.'}
    KpiHistory:
      type: object
      required: [interval_ms, points]
      properties:
        interval_ms: {type: integer, description: Site time between two samples (5000).}
        points:
          type: array
          description: At most an hour of samples (720), oldest first.
          items: {$ref: '#/components/schemas/Kpis'}
    DwellSettings:
      type: object
      required: [skipping_enabled, max_dwell_ms, rule]
      properties:
        skipping_enabled: {type: boolean}
        max_dwell_ms: {type: integer}
        rule: {$ref: '#/components/schemas/SkipRule'}

    SnapshotEvent:
      type: object
      required: [at, kpis, robots, pickers]
      properties:
        at: {$ref: '#/components/schemas/Timestamp'}
        kpis: {$ref: '#/components/schemas/Kpis'}
        robots:
          type: array
          items: {$ref: '#/components/schemas/Robot'}
        pickers:
          type: array
          items: {$ref: '#/components/schemas/Picker'}
    AssignmentEvent:
      type: object
      required: [at, robot_id, robot_label, orders, stops]
      properties:
        at: {$ref: '#/components/schemas/Timestamp'}
        robot_id: {$ref: '#/components/schemas/Id'}
        robot_label: {type: string}
        orders:
          type: array
          items: {$ref: '#/components/schemas/Id'}
        stops: {type: integer}
    DispatchEvent:
      type: object
      required: [at, picker_id, picker_label, robot_id, robot_label, walk_m, reason]
      properties:
        at: {$ref: '#/components/schemas/Timestamp'}
        picker_id: {$ref: '#/components/schemas/Id'}
        picker_label: {type: string}
        robot_id: {$ref: '#/components/schemas/Id'}
        robot_label: {type: string}
        walk_m: {type: number}
        reason: {type: string}
    SkipEvent:
      type: object
      required: [at, robot_id, robot_label, from, to, dwell_ms, max_dwell_ms, rule, reason, candidates]
      properties:
        at: {$ref: '#/components/schemas/Timestamp'}
        robot_id: {$ref: '#/components/schemas/Id'}
        robot_label: {type: string}
        from: {$ref: '#/components/schemas/Location'}
        to: {$ref: '#/components/schemas/Location'}
        dwell_ms: {type: integer}
        max_dwell_ms: {type: integer}
        rule: {$ref: '#/components/schemas/SkipRule'}
        reason: {type: string}
        candidates:
          type: array
          items:
            type: object
            required: [fiducial, score]
            properties:
              fiducial: {$ref: '#/components/schemas/Id'}
              score:
                type: ['number', 'null']
                description: >-
                  The candidate's score under the rule, higher is better; for
                  expected_gain the time in seconds a skip there is expected
                  to save (negative: to lose).
    PickConfirmedEvent:
      type: object
      required: [at, picker_id, robot_id, order_id, line_id, sku, quantity, dwell_ms]
      properties:
        at: {$ref: '#/components/schemas/Timestamp'}
        picker_id: {$ref: '#/components/schemas/Id'}
        robot_id: {$ref: '#/components/schemas/Id'}
        order_id: {$ref: '#/components/schemas/Id'}
        line_id: {$ref: '#/components/schemas/Id'}
        sku: {type: string}
        quantity: {type: integer}
        dwell_ms: {type: integer}
    ShortReportedEvent:
      type: object
      required: [at, picker_id, robot_id, order_id, line_id, sku, quantity, picked_quantity, reason]
      properties:
        at: {$ref: '#/components/schemas/Timestamp'}
        picker_id: {$ref: '#/components/schemas/Id'}
        robot_id: {$ref: '#/components/schemas/Id'}
        order_id: {$ref: '#/components/schemas/Id'}
        line_id: {$ref: '#/components/schemas/Id'}
        sku: {type: string}
        quantity: {type: integer}
        picked_quantity: {type: integer}
        reason: {type: string}
    RobotStateEvent:
      type: object
      description: |
        Published with each snapshot, just before it, for every robot whose
        state differs from the previous snapshot's: `from` is the state that
        snapshot showed, `at` the new snapshot's time. A state held for less
        than the snapshot interval (500 ms) may not show.
      required: [at, robot_id, robot_label, from, to]
      properties:
        at: {$ref: '#/components/schemas/Timestamp'}
        robot_id: {$ref: '#/components/schemas/Id'}
        robot_label: {type: string}
        from: {type: string}
        to: {type: string}
    OrderStateEvent:
      type: object
      description: |
        An order changed state: queued -> assigned when a robot takes it,
        -> packed when its robot unloads, queued -> cancelled, and assigned,
        picking or picked -> cancelled when it is cancelled while a robot out
        of service holds it. A new order is reported once as queued -> queued,
        so that a dashboard can list it. A packed or cancelled order's
        lines_short and units_short count its short lines and the units they
        lacked (0 and 0: none; always 0 for the other steps). At a restart the
        server's corrections are published too, before any other event of
        the run: assigned -> queued for an order that no robot holds units
        of, assigned -> packed for one whose lines were all done.
      required: [at, order_id, external_id, from, to, lines_short, units_short]
      properties:
        at: {$ref: '#/components/schemas/Timestamp'}
        order_id: {$ref: '#/components/schemas/Id'}
        external_id: {type: string}
        from: {$ref: '#/components/schemas/OrderState'}
        to: {$ref: '#/components/schemas/OrderState'}
        lines_short: {type: integer, minimum: 0}
        units_short: {type: integer, minimum: 0}
    FleetEvent:
      type: object
      description: |
        Published with every snapshot: the same robots and pickers in
        columns, in id order (index i is robot or picker i), about 20 bytes a
        robot, so that a dashboard of a 1,000-robot site streams well under
        200 kB/s. Positions are in decimetres in the site frame; state[i]
        indexes states; dwell_ms is how long the robot has dwelt at `at` (-1:
        not dwelling); stop (a fiducial id), zone and heading_to (a robot id)
        are -1 when none; a picker's x_dm and y_dm are null when its position
        is unknown. Labels, orders and the rest: GET /v1/robots, /v1/pickers.
      required: [at, kpis, robots, pickers]
      properties:
        at: {$ref: '#/components/schemas/Timestamp'}
        kpis: {$ref: '#/components/schemas/Kpis'}
        robots:
          type: object
          required: [states, state, x_dm, y_dm, dwell_ms, stop]
          properties:
            states:
              type: array
              items: {type: string, enum: [idle, inducting, driving, waiting, picking, packing, paused, offline, charging]}
            state: {type: array, items: {type: integer, minimum: 0}}
            x_dm: {type: array, items: {type: integer}}
            y_dm: {type: array, items: {type: integer}}
            dwell_ms: {type: array, items: {type: integer, minimum: -1}}
            stop: {type: array, items: {type: integer, minimum: -1}}
        pickers:
          type: object
          required: [states, state, x_dm, y_dm, zone, heading_to]
          properties:
            states: {type: array, items: {type: string, enum: [logged_out, idle, walking, picking, at_station]}}
            state: {type: array, items: {type: integer, minimum: 0}}
            x_dm: {type: array, items: {type: [integer, 'null']}}
            y_dm: {type: array, items: {type: [integer, 'null']}}
            zone: {type: array, items: {type: integer, minimum: -1}}
            heading_to: {type: array, items: {type: integer, minimum: -1}}
    DroppedEvent:
      type: object
      required: [dropped, reason]
      properties:
        dropped:
          type: integer
          minimum: 0
          description: >-
            Events this subscriber lost just before the next one. For
            `expired`, counted over every type (the server no longer knows
            the types of the events it let go), so it may count some that
            `types` would not have selected. For `restarted`, the events of
            the new run it no longer keeps, counted likewise (the old run's
            after the id are beyond counting). For `unknown_id`, 0.
        reason:
          type: string
          enum: [slow, expired, unknown_id, restarted]
          description: >-
            slow: this client's queue was full (it read too slowly);
            expired: it resumed after events the server no longer keeps;
            unknown_id: it resumed from an id ahead of any this server has
            given (a bogus id); restarted: it resumed from an id of an
            earlier run of the server. After unknown_id or restarted its
            state should be rebuilt.
