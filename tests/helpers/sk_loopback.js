// Preloaded into the Signal K server by the tests (node -r): every listening socket is bound to
// 127.0.0.1 and every outgoing connection or datagram to a host that is not loopback is refused,
// so the server neither listens on nor sends to any other interface (it has no setting for that).
'use strict';
const net = require('net');
const dgram = require('dgram');
const LOOP = '127.0.0.1';
const isLoop = (h) => h === undefined || h === null || h === '' || h === 'localhost' ||
  /^127\./.test(String(h)) || h === '::1' || h === '::ffff:127.0.0.1';

const listen = net.Server.prototype.listen;
net.Server.prototype.listen = function (...args) {
  if (args[0] !== null && typeof args[0] === 'object') {
    if (args[0].path === undefined) args[0] = { ...args[0], host: LOOP };
  } else if (typeof args[0] === 'number' || (typeof args[0] === 'string' && /^\d+$/.test(args[0]))) {
    if (typeof args[1] === 'string') args[1] = LOOP; else args.splice(1, 0, LOOP);
  }
  return listen.apply(this, args);
};

const connect = net.Socket.prototype.connect;
net.Socket.prototype.connect = function (...args) {
  const o = args[0] !== null && typeof args[0] === 'object' ? args[0] : { port: args[0], host: args[1] };
  if (o.path === undefined && !isLoop(o.host)) {
    const err = new Error(`loopback-only test server: refused connection to ${o.host}`);
    process.nextTick(() => this.destroy(err));
    return this;
  }
  return connect.apply(this, args);
};

const bind = dgram.Socket.prototype.bind;
dgram.Socket.prototype.bind = function (...args) {
  if (args[0] !== null && typeof args[0] === 'object') args[0] = { ...args[0], address: LOOP };
  else if (typeof args[1] === 'string') args[1] = LOOP;
  else if (typeof args[0] === 'number') args.splice(1, 0, LOOP);
  else if (args.length === 0 || typeof args[0] === 'function') args.unshift(0, LOOP);
  return bind.apply(this, args);
};
const send = dgram.Socket.prototype.send;
dgram.Socket.prototype.send = function (...args) {
  const host = args.find((a, i) => i > 0 && typeof a === 'string');
  if (host !== undefined && !isLoop(host)) {
    const cb = args.find((a) => typeof a === 'function');
    if (cb) process.nextTick(cb, new Error(`loopback-only test server: refused datagram to ${host}`));
    return;
  }
  return send.apply(this, args);
};
