// golden case sparse_4_8_2-plan-chain3.8
// W-bit two's-complement adder (SUB = 1: subtractor) on one carry chain. Kept as its own
// hierarchy so that synthesis does not merge adder trees into carry-save sums.
`timescale 1ns / 1ps
`default_nettype none
(* keep_hierarchy = "yes" *)
module sparse_4_8_2_add #(
    parameter W = 8,
    parameter SUB = 0
) (
    input  wire [W-1:0] a,
    input  wire [W-1:0] b,
    output wire [W-1:0] s
);
    generate
        if (SUB != 0) begin : g_sub
            assign s = a - b;
        end else begin : g_add
            assign s = a + b;
        end
    endgenerate
endmodule
`default_nettype wire
