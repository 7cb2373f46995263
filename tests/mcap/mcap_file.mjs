// What both checks open an MCAP file with: its bytes, the zstd handler and the indexed reader
// (@mcap/core, the format's reference library).
import { McapIndexedReader } from "@mcap/core";
import { decompress } from "fzstd";

export const decompressHandlers = {
  zstd: (data, size) => decompress(data, new Uint8Array(Number(size))),
};

export function indexedReader(bytes) {
  const readable = {
    size: async () => BigInt(bytes.length),
    read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
  };
  return McapIndexedReader.Initialize({ readable, decompressHandlers });
}
