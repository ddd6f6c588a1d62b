// An independent vehicle fleet: N virtual AGVs of npm vda-5050-lib 1.4.0
// (its VirtualAgvAdapter, VDA 5050 2.0.0), so that our master control can be
// tested against vehicles it did not write.
//
//   node virtual_agv_fleet.mjs --broker HOST:PORT --count N --node F12 --x X --y Y
//        [--theta T] [--manufacturer fleetpick] [--serial-prefix amr] [--map-id site]
//        [--speed 1.0] [--time-lapse 1] [--state-interval 1]
//
// Serials are PREFIX-001, PREFIX-002, ... (as agv-sim names them); every
// vehicle starts on node --node at (x, y, theta) on map --map-id.
// Prints "virtual-agv: N vehicles online" once all are connected, then
// runs until SIGTERM/SIGINT: each vehicle stops (connection OFFLINE), and
// the process exits 0 ("virtual-agv: stopped").
//
// The adapter has no waitForTrigger, so this subclass adds two actions
// (docs/vda5050.md, "The trigger"):
//   - waitForTrigger (node): RUNNING until triggered, then FINISHED;
//     cancelOrder fails it (FAILED), as a skip needs;
//   - fleetpick.trigger (instant), actionParameters [{key: "actionId",
//     value: <the waitForTrigger's actionId>}]: FINISHED and the wait
//     finishes; FAILED when no such wait is RUNNING on this vehicle.
import { createRequire } from 'node:module';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const webDir = process.env.FLEETPICK_WEB_DIR ?? resolve(here, '../../web');
const require = createRequire(join(webDir, 'package.json'));
const { AgvController, VirtualAgvAdapter, ActionStatus } = require('vda-5050-lib');

function parseArgs(argv) {
  const o = {
    broker: '', count: 0, node: '', x: NaN, y: NaN, theta: 0, manufacturer: 'fleetpick',
    'serial-prefix': 'amr', 'map-id': 'site', speed: 1.0, 'time-lapse': 1, 'state-interval': 1,
  };
  const numeric = new Set(['count', 'x', 'y', 'theta', 'speed', 'time-lapse', 'state-interval']);
  for (let i = 0; i < argv.length; i += 2) {
    const key = argv[i]?.startsWith('--') ? argv[i].slice(2) : undefined;
    if (key === undefined || !(key in o) || i + 1 >= argv.length) {
      throw new Error(`bad argument ${argv[i]} (see the usage at the top of this file)`);
    }
    o[key] = numeric.has(key) ? Number(argv[i + 1]) : argv[i + 1];
    if (numeric.has(key) && !Number.isFinite(o[key])) throw new Error(`--${key}: expected a number, got ${argv[i + 1]}`);
  }
  if (!/^[^:]+:\d+$/.test(o.broker)) throw new Error(`--broker: expected HOST:PORT, got '${o.broker}'`);
  if (!(Number.isInteger(o.count) && o.count > 0)) throw new Error('--count: expected a positive integer');
  if (!o.node) throw new Error('--node: the start node id is required');
  if (!Number.isFinite(o.x) || !Number.isFinite(o.y)) throw new Error('--x and --y are required');
  if (!(o.speed > 0) || !(o['time-lapse'] > 0) || !(o['state-interval'] > 0)) {
    throw new Error('--speed, --time-lapse and --state-interval must be > 0');
  }
  return o;
}

const WAIT = 'waitForTrigger';
const TRIGGER = 'fleetpick.trigger';
// Set on a waitForTrigger's action parameters when it is triggered: its
// RUNNING status lasts for that many seconds (the adapter's own duration
// mechanism), i.e. it finishes on the next tick. Until then it has none,
// and RUNNING lasts forever.
const TRIGGERED_KEY = 'fleetpick.triggeredAfter';

const paramOf = (action, key) => action.actionParameters?.find((p) => p.key === key)?.value;

class TriggerableVirtualAgv extends VirtualAgvAdapter {
  constructor(controller, adapterOptions, debug) {
    super(controller, adapterOptions, debug);
    this._waits = new Map();  // actionId -> the waitForTrigger action being executed
  }

  get name() {
    return 'TriggerableVirtualAgv';
  }

  executeAction(context) {
    if (context.action.actionType === WAIT && context.scope === 'node') {
      this._waits.set(context.action.actionId, context.action);
    }
    super.executeAction(context);
  }

  _waitRunning(actionId) {
    const s = this.controller.currentState.actionStates?.find((a) => a.actionId === actionId);
    return this._waits.has(actionId) && s?.actionStatus === ActionStatus.Running;
  }

  get actionDefinitions() {
    return [
      ...super.actionDefinitions,
      {
        actionType: WAIT,
        actionScopes: 'node',
        transitions: {
          ON_INIT: { next: ActionStatus.Running },
          ON_CANCEL: {},  // cancelOrder: FAILED
          [ActionStatus.Running]: { durationTime: [TRIGGERED_KEY, Infinity], next: ActionStatus.Finished },
          [ActionStatus.Finished]: {
            resultDescription: (ctx) => {
              this._waits.delete(ctx.action.actionId);
              return 'triggered';
            },
          },
          [ActionStatus.Failed]: {
            errorDescription: (ctx) => {
              this._waits.delete(ctx.action.actionId);
              return 'waitForTrigger canceled';
            },
          },
        },
      },
      {
        actionType: TRIGGER,
        actionScopes: 'instant',
        actionParameterConstraints: { actionId: (v) => typeof v === 'string' && v.length > 0 },
        actionExecutable: (action) => {
          const id = paramOf(action, 'actionId');
          return this._waitRunning(id) ? '' : `waitForTrigger ${id} is not running`;
        },
        transitions: {
          ON_INIT: { next: ActionStatus.Finished },
          [ActionStatus.Finished]: {
            resultDescription: (ctx) => `triggered ${paramOf(ctx.action, 'actionId')}`,
            linkedState: (ctx) => {
              const wait = this._waits.get(paramOf(ctx.action, 'actionId'));
              if (wait) {
                wait.actionParameters = [...(wait.actionParameters ?? []), { key: TRIGGERED_KEY, value: 0 }];
              }
              return {};
            },
          },
          [ActionStatus.Failed]: { errorDescription: () => `${TRIGGER} failed` },
        },
      },
    ];
  }
}

let options;
try {
  options = parseArgs(process.argv.slice(2));
} catch (e) {
  console.error(`virtual-agv: ${e.message}`);
  process.exit(2);
}
const [host, port] = options.broker.split(':');
const agvs = [];
for (let k = 1; k <= options.count; ++k) {
  const agvId = {
    manufacturer: options.manufacturer,
    serialNumber: `${options['serial-prefix']}-${String(k).padStart(3, '0')}`,
  };
  agvs.push(new AgvController(
    agvId,
    { interfaceName: 'uagv', transport: { brokerUrl: `mqtt://${host}:${port}` }, vdaVersion: '2.0.0' },
    { agvAdapterType: TriggerableVirtualAgv, publishStateInterval: options['state-interval'] * 1000 },
    {
      initialPosition: {
        mapId: options['map-id'], x: options.x, y: options.y, theta: options.theta, lastNodeId: options.node,
      },
      vehicleSpeed: options.speed,
      timeLapse: options['time-lapse'],
    }));
}

let stopping = false;
async function stop(signal) {
  if (stopping) return;
  stopping = true;
  console.log(`virtual-agv: ${signal}, stopping ${agvs.length} vehicles`);
  const hard = setTimeout(() => {
    console.log('virtual-agv: stop timed out');
    process.exit(1);
  }, 10_000);
  hard.unref();
  await Promise.allSettled(agvs.map((a) => a.stop()));
  console.log('virtual-agv: stopped');
  process.exit(0);
}
process.on('SIGTERM', () => stop('SIGTERM'));
process.on('SIGINT', () => stop('SIGINT'));

try {
  await Promise.all(agvs.map((a) => a.start()));
  console.log(`virtual-agv: ${agvs.length} vehicles online`);
} catch (e) {
  console.error(`virtual-agv: start failed: ${e.message}`);
  process.exit(1);
}
