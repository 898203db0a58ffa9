#!/usr/bin/env python3
"""Reads one full framebuffer from a VNC server (RFB 3.8, no authentication, raw encoding) and writes a PPM:
what a remote-desktop client of the console receives. Usage: rfb-snapshot.py HOST PORT OUT.ppm"""
import socket
import struct
import sys


def read_exact(sock, n):
    data = bytearray()
    while len(data) < n:
        chunk = sock.recv(n - len(data))
        if not chunk:
            raise ConnectionError("server closed the connection")
        data += chunk
    return bytes(data)


def main():
    host, port, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    sock = socket.create_connection((host, port), timeout=10)
    version = read_exact(sock, 12)
    if not version.startswith(b"RFB "):
        sys.exit(f"not a VNC server: {version!r}")
    sock.sendall(b"RFB 003.008\n")
    count = read_exact(sock, 1)[0]
    types = read_exact(sock, count)
    if 1 not in types:
        sys.exit(f"server wants authentication (security types {list(types)})")
    sock.sendall(b"\x01")
    if struct.unpack(">I", read_exact(sock, 4))[0] != 0:
        sys.exit("security handshake failed")
    sock.sendall(b"\x01")  # shared
    width, height = struct.unpack(">HH", read_exact(sock, 4))
    read_exact(sock, 16)  # server pixel format
    name_length = struct.unpack(">I", read_exact(sock, 4))[0]
    read_exact(sock, name_length)
    # 32 bpp, depth 24, little endian, true colour, red at bit 16, green 8, blue 0.
    sock.sendall(struct.pack(">B3xBBBBHHHBBB3x", 0, 32, 24, 0, 1, 255, 255, 255, 16, 8, 0))
    sock.sendall(struct.pack(">BBh", 2, 0, 1) + struct.pack(">i", 0))  # encodings: raw only
    sock.sendall(struct.pack(">BBHHHH", 3, 0, 0, 0, width, height))
    frame = bytearray(width * height * 3)
    covered = 0
    while covered < width * height:
        message = read_exact(sock, 1)[0]
        if message != 0:
            if message == 2:  # bell
                continue
            if message == 3:  # server cut text
                read_exact(sock, 3)
                read_exact(sock, struct.unpack(">I", read_exact(sock, 4))[0])
                continue
            sys.exit(f"unexpected server message {message}")
        read_exact(sock, 1)
        rectangles = struct.unpack(">H", read_exact(sock, 2))[0]
        for _ in range(rectangles):
            x, y, w, h, encoding = struct.unpack(">HHHHi", read_exact(sock, 12))
            if encoding != 0:
                sys.exit(f"server sent encoding {encoding}, asked for raw")
            pixels = read_exact(sock, w * h * 4)
            for row in range(h):
                for col in range(w):
                    b, g, r = pixels[(row * w + col) * 4:(row * w + col) * 4 + 3]
                    at = ((y + row) * width + x + col) * 3
                    frame[at:at + 3] = bytes((r, g, b))
            covered += w * h
    with open(out, "wb") as f:
        f.write(b"P6\n%d %d\n255\n" % (width, height) + bytes(frame))
    print(f"rfb-snapshot: {width}x{height} from {host}:{port}", file=sys.stderr)


if __name__ == "__main__":
    main()
