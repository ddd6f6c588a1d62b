// The SQLite schema's history. Append a step for every change; never edit a
// step that has shipped, since databases out there are at its version.
#include "fleetpick/store/sqlite_store.h"

namespace fleetpick::store {

const std::vector<SqliteMigration>& sqlite_migrations() {
  static const std::vector<SqliteMigration> migrations = {
      {1, "orders, their lines and the submissions (idempotency keys) that created them",
       R"sql(
CREATE TABLE submissions (
  id INTEGER PRIMARY KEY,
  idempotency_key TEXT NOT NULL UNIQUE,
  fingerprint TEXT NOT NULL,          -- SHA-256 of the submitted orders
  received_at INTEGER NOT NULL,       -- ms since the Unix epoch
  first_order_id INTEGER NOT NULL,    -- its orders have consecutive ids
  order_count INTEGER NOT NULL CHECK (order_count > 0)
);
CREATE TABLE orders (
  id INTEGER PRIMARY KEY CHECK (id >= 0),   -- OrderId: dense from 0
  external_id TEXT NOT NULL UNIQUE,
  submission_id INTEGER NOT NULL REFERENCES submissions(id),
  priority INTEGER NOT NULL,
  due_at INTEGER,
  received_at INTEGER NOT NULL,
  state TEXT NOT NULL CHECK (state IN ('queued', 'assigned', 'packed', 'cancelled')),
  robot INTEGER,
  assigned_at INTEGER,
  finished_at INTEGER,
  updated_at INTEGER NOT NULL
);
CREATE TABLE order_lines (
  order_id INTEGER NOT NULL REFERENCES orders(id),
  line_no INTEGER NOT NULL CHECK (line_no >= 0),
  sku TEXT NOT NULL CHECK (sku <> ''),
  quantity INTEGER NOT NULL CHECK (quantity > 0),
  function TEXT NOT NULL CHECK (function IN ('pick', 'place', 'maintenance')),
  state TEXT NOT NULL DEFAULT 'open' CHECK (state IN ('open', 'picked', 'short')),
  picked_quantity INTEGER NOT NULL DEFAULT 0 CHECK (picked_quantity BETWEEN 0 AND quantity),
  picker INTEGER,
  picked_at INTEGER,
  short_at INTEGER,
  short_reason TEXT,
  PRIMARY KEY (order_id, line_no)
) WITHOUT ROWID;
)sql"},
      {2, "audit log of admin actions; index of the unfinished orders for recovery",
       R"sql(
CREATE TABLE audit_log (
  seq INTEGER PRIMARY KEY,
  at INTEGER NOT NULL,
  actor TEXT NOT NULL CHECK (actor <> ''),
  action TEXT NOT NULL CHECK (action <> ''),
  target TEXT NOT NULL,
  detail TEXT NOT NULL
);
CREATE INDEX orders_unfinished ON orders(id) WHERE state IN ('queued', 'assigned');
)sql"},
      {3, "release times: an order may be held until a given time",
       R"sql(
ALTER TABLE orders ADD COLUMN release_at INTEGER;
)sql"},
      {4, "index of the orders by state, for listing the orders in one state by id",
       R"sql(
CREATE INDEX orders_by_state ON orders(state, id);
)sql"},
      // Every write to an order or one of its lines gives the order the next
      // revision: the statements that write an order row set it themselves
      // (sqlite_store.cpp; an AFTER trigger would write each row twice, and
      // cost a quarter of the intake rate), a trigger does it for the lines.
      // One writer commits at a time, so revisions rise in commit order and a
      // reader that has seen revision r has seen every change up to r.
      {5, "revisions: each order's last change numbered in commit order, for the change feed",
       R"sql(
ALTER TABLE orders ADD COLUMN revision INTEGER;
UPDATE orders SET revision = id + 1;
CREATE UNIQUE INDEX orders_by_revision ON orders(revision);
CREATE TRIGGER orders_revision_on_line_update AFTER UPDATE ON order_lines BEGIN
  UPDATE orders SET revision = (SELECT coalesce(max(revision), 0) + 1 FROM orders)
  WHERE id = NEW.order_id;
END;
)sql"},
      // A cancelled order's robot now means units of it are in that robot's
      // totes (order_store.h). Before, a cancel kept any robot. It is dropped
      // here where nothing was picked, where the audit log has the unload
      // (unload_cancelled), and where the robot packed an order with units
      // after the cancel: a tour ends with every tote emptied at packing
      // (an order a restart marked packed, with nothing picked, was no
      // tour).
      {6,
       "a cancelled order keeps its robot only while units of it are aboard (indexed); audit "
       "entries indexed by action",
       R"sql(
WITH last_packed AS MATERIALIZED (
  SELECT o.robot, max(o.finished_at) AS at FROM orders o
  WHERE o.state = 'packed'
    AND EXISTS (SELECT 1 FROM order_lines l WHERE l.order_id = o.id AND l.picked_quantity > 0)
  GROUP BY o.robot)
UPDATE orders SET robot = NULL
WHERE state = 'cancelled' AND robot IS NOT NULL AND (
  NOT EXISTS (SELECT 1 FROM order_lines l WHERE l.order_id = orders.id AND l.picked_quantity > 0)
  OR EXISTS (SELECT 1 FROM audit_log a WHERE a.action = 'unload_cancelled'
             AND a.target = orders.external_id)
  OR EXISTS (SELECT 1 FROM last_packed p WHERE p.robot = orders.robot
             AND p.at > orders.finished_at));
CREATE INDEX orders_units_aboard ON orders(id) WHERE state = 'cancelled' AND robot IS NOT NULL;
CREATE INDEX audit_by_action ON audit_log(action, seq);
)sql"},
      // Each group commits its number here, so that the writes of a group
      // whose COMMIT failed are applied again only if it did not commit.
      {7, "the commit marker: the number of the last write group committed",
       R"sql(
CREATE TABLE commit_marker (
  id INTEGER PRIMARY KEY CHECK (id = 0),
  last_group INTEGER NOT NULL CHECK (last_group >= 0)
);
INSERT INTO commit_marker VALUES (0, 0);
)sql"},
  };
  return migrations;
}

int sqlite_schema_version() { return sqlite_migrations().back().version; }

}  // namespace fleetpick::store
