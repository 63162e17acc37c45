/* proto/ioguard.h: keeps libzmq's stream engine out of a state it cannot
 * leave without aborting the process.
 *
 * Owns: the process's epoll_ctl and epoll_wait (libzmq's I/O threads are their
 * only callers), and one rule: a connection error (EPOLLERR, EPOLLHUP) is not
 * reported for a descriptor whose reader is not reading (EPOLLIN not
 * registered). It is reported when the reader registers EPOLLIN again: a
 * socket's error is sticky, so the reader then meets it as the failed read it
 * is, and closes the connection the normal way.
 *
 * Why: in libzmq 4.3.4 (Debian 12), an engine whose receive queue is full stops
 * reading; told of an error then, it marks itself failed (`_io_error`) while
 * messages it has already read wait in its buffer. A ZeroMQ PING among them,
 * decoded once the queue drains, makes it write its PONG, and writing with
 * `_io_error` set is an assertion ("Assertion failed: !_io_error
 * (src/stream_engine_base.cpp:331)", abort). A ZeroMQ heartbeat timer due on
 * such a connection does the same. Any peer past the handshake can bring it
 * about with a burst of frames, a PING and a TCP reset (upstream issues
 * zeromq/libzmq#4364 and #4841, unfixed in 4.3.5 and master). With the error
 * held back, `_io_error` is never set, so neither path can be reached.
 *
 * The interposition works because the tessera executable defines the two
 * functions and libzmq.so calls them through its PLT; a program that links
 * proto/link.o gets them (link.c refers to ioguard_held). Callers of the real
 * system calls are served unchanged.
 *
 * Not here: ZeroMQ sockets (link.c). */
#ifndef TESSERA_PROTO_IOGUARD_H
#define TESSERA_PROTO_IOGUARD_H

#include <stdint.h>

/* How many times a connection error has been held back in this process. */
uint64_t ioguard_held(void);

/* Whether the interposed epoll_ctl has been called in this process: 1 once
 * libzmq has registered a descriptor through it (the guard is in force), 0
 * before or if the process's libzmq does not use epoll. */
int ioguard_active(void);

#endif
