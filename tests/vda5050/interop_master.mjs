// A third-party master control drives `fleetpick agv-sim`: the
// MasterController of npm vda-5050-lib 1.4.0 (VDA 5050 2.0.0, an independent
// implementation that validates every message it sends and receives against
// its own 2.0.0 schemas).
//
//   node interop_master.mjs PORT MANUFACTURER SERIAL START_X START_Y START_NODE [horizon]
//
// 1. An order with a waitForTrigger at F12 and a drive on to F40; the
//    master triggers it with our fleetpick.trigger instant action once it
//    runs; the order must end without error.
// 2. A skip: a second order waits at F41; cancelOrder; the order must end
//    "by cancelation"; then a new order from the vehicle's node completes.
//    With `horizon` (for vda-5050-lib's own virtual AGV,
//    virtual_agv_fleet.mjs) the second order goes on past F41 to F42 as
//    unreleased horizon, as our master sends it (base up to the pick), and
//    the skip counts when cancelOrder is FINISHED: that vehicle publishes the
//    failed wait one state before cancelOrder FINISHED, and this library's
//    master already calls the order processed, not canceled, on the first.
// Prints "interop: ok" and exits 0, or "interop: FAILED ..." and exits 1.
// Bounded: gives up after 60 s.
import { createRequire } from 'node:module';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const webDir = process.env.FLEETPICK_WEB_DIR ?? resolve(here, '../../web');
const require = createRequire(join(webDir, 'package.json'));
const { MasterController, createUuid } = require('vda-5050-lib');

const [port, manufacturer, serial, sx, sy, startNode, mode] = process.argv.slice(2);
const withHorizon = mode === 'horizon';
const agvId = { manufacturer, serialNumber: serial };
const x0 = Number(sx);
const y0 = Number(sy);

const fail = (why) => {
  console.log(`interop: FAILED ${why}`);
  process.exit(1);
};
setTimeout(() => fail('timeout after 60 s'), 60_000).unref();

const mc = new MasterController(
  { interfaceName: 'uagv', transport: { brokerUrl: `mqtt://127.0.0.1:${port}` }, vdaVersion: '2.0.0' },
  { targetAgvs: agvId });

const node = (nodeId, seq, x, y, actions = [], released = true) => ({
  nodeId, sequenceId: seq, released,
  nodePosition: { x, y, theta: 0, mapId: 'site', allowedDeviationXY: 0.2 }, actions,
});
const edge = (from, to, seq, released = true) => ({
  edgeId: `e-${from}-${to}`, sequenceId: seq, released, startNodeId: from, endNodeId: to, actions: [],
});
const wait = (id) => ({
  actionType: 'waitForTrigger', actionId: id, blockingType: 'HARD',
  actionParameters: [{ key: 'triggerType', value: 'pickerConfirm' }],
});

// Runs one order; resolves with { byCancelation } when processed.
function runOrder(order, onRunning) {
  return new Promise((resolvePromise, reject) => {
    mc.assignOrder(agvId, order, {
      onOrderProcessed: (err, byCancelation, active, ctx) => {
        if (err) reject(new Error(`order ${order.orderId}: ${err.message}`));
        else resolvePromise({ byCancelation, state: ctx.state });
      },
      onActionStateChanged: (actionState, err, action) => {
        console.log(`interop: ${order.orderId} action ${action.actionId} ${actionState.actionStatus}`);
        if (actionState.actionStatus === 'RUNNING' && action.actionType === 'waitForTrigger') onRunning(action);
      },
      onNodeTraversed: (n) => console.log(`interop: ${order.orderId} traversed ${n.nodeId}`),
    }).catch(reject);
  });
}

function instant(actions) {
  return new Promise((resolvePromise, reject) => {
    // 2.0.0 names the array instantActions (2.1.0: actions).
    mc.initiateInstantActions(agvId, { instantActions: actions }, {
      onActionStateChanged: (s, err, action) => {
        console.log(`interop: instant ${action.actionType} ${s.actionStatus}`);
        if (s.actionStatus === 'FINISHED') resolvePromise();
        if (s.actionStatus === 'FAILED') reject(new Error(`${action.actionType} failed: ${s.resultDescription}`));
      },
      onActionError: (err, action) => reject(new Error(`${action.actionType}: ${err.message}`)),
    }).catch(reject);
  });
}

try {
  await mc.start();
  // Wait for the vehicle to be online.
  await new Promise((resolvePromise) => {
    mc.trackAgvs((subject, connectionState) => {
      if (subject.serialNumber === serial && connectionState === 'ONLINE') resolvePromise();
    });
  });
  console.log(`interop: ${serial} online`);

  // 1. A pick with waitForTrigger, triggered by the master.
  const pick = createUuid();
  const first = {
    orderId: createUuid(), orderUpdateId: 0,
    nodes: [node(startNode, 0, x0, y0), node('F12', 2, x0 + 2, y0, [wait(pick)]), node('F40', 4, x0 + 2, y0 + 1)],
    edges: [edge(startNode, 'F12', 1), edge('F12', 'F40', 3)],
  };
  const r1 = await runOrder(first, (action) => {
    instant([{
      actionType: 'fleetpick.trigger', actionId: createUuid(), blockingType: 'NONE',
      actionParameters: [{ key: 'actionId', value: action.actionId }],
    }]).catch((e) => fail(e.message));
  });
  if (r1.byCancelation) fail('first order was canceled');
  console.log('interop: order 1 completed with its pick');

  // 2. A skip: cancel while waiting, then a new order from the node.
  const second = {
    orderId: createUuid(), orderUpdateId: 0,
    nodes: [node('F40', 0, x0 + 2, y0 + 1), node('F41', 2, x0 + 4, y0 + 1, [wait(createUuid())])],
    edges: [edge('F40', 'F41', 1)],
  };
  if (withHorizon) {
    second.nodes.push(node('F42', 4, x0 + 6, y0 + 1, [], false));
    second.edges.push(edge('F41', 'F42', 3, false));
  }
  let canceled;
  const r2 = await runOrder(second, () => {
    canceled = instant([{ actionType: 'cancelOrder', actionId: createUuid(), blockingType: 'NONE' }]);
    canceled.catch((e) => fail(e.message));
  });
  if (withHorizon && canceled) {
    await canceled;
    if (r2.state.actionStates.find((a) => a.actionType === 'waitForTrigger')?.actionStatus !== 'FAILED') {
      fail('second order: the canceled waitForTrigger did not fail');
    }
  } else if (!r2.byCancelation) {
    fail('second order was not ended by cancelation');
  }
  console.log('interop: order 2 canceled while waiting (skip)');
  const third = {
    orderId: createUuid(), orderUpdateId: 0,
    nodes: [node('F41', 0, x0 + 4, y0 + 1), node('F12', 2, x0 + 2, y0)],
    edges: [edge('F41', 'F12', 1)],
  };
  const r3 = await runOrder(third, () => {});
  if (r3.byCancelation) fail('third order was canceled');
  console.log('interop: order 3 (after the skip) completed');
  await mc.stop();
  console.log('interop: ok');
  process.exit(0);
} catch (e) {
  fail(e.message);
}
