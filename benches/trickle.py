import socket, sys, time, threading
# N clients that send a request's headers one byte every `gap` seconds, for up to `total` s;
# reports when the server closed each
n, gap, total = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
port = int(sys.argv[4])
req = b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: " + b"a" * 200 + b"\r\n\r\n"
closed = []
def client(k):
    s = socket.create_connection(("127.0.0.1", port))
    t0 = time.time()
    i = 0
    try:
        while time.time() - t0 < total and i < len(req):
            s.send(req[i:i+1]); i += 1
            time.sleep(gap)
        s.settimeout(total)
        data = s.recv(4096)
        closed.append((time.time() - t0, i, data[:40]))
    except Exception as e:
        closed.append((time.time() - t0, i, repr(e)[:40]))
ts = [threading.Thread(target=client, args=(k,)) for k in range(n)]
[t.start() for t in ts]; [t.join() for t in ts]
closed.sort()
print("trickling clients:", n, "closed after s (min/median/max):", round(closed[0][0],1), round(closed[len(closed)//2][0],1), round(closed[-1][0],1), "bytes sent median", closed[len(closed)//2][1], "first reply", closed[0][2])
