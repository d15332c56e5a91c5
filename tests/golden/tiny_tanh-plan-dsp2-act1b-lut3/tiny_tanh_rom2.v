// golden case tiny_tanh-plan-dsp2-act1b-lut3
// 64 x 8-bit ROM (constants), registered read.
`timescale 1ns / 1ps
`default_nettype none
module tiny_tanh_rom2 (
    input  wire                  clk,
    input  wire                  en,
    input  wire [5:0] addr,
    output reg  [7:0] q
);
    // Vivado reads rom_style "block"; Yosys (which defines YOSYS) spells a LUT ROM "logic".
`ifdef YOSYS
    (* rom_style = "block" *)
`else
    (* rom_style = "block" *)
`endif
    reg [7:0] mem [0:63];
    initial begin
        mem[0] = 8'h80;
        mem[1] = 8'h80;
        mem[2] = 8'h80;
        mem[3] = 8'h80;
        mem[4] = 8'h80;
        mem[5] = 8'h80;
        mem[6] = 8'h80;
        mem[7] = 8'h80;
        mem[8] = 8'h80;
        mem[9] = 8'h80;
        mem[10] = 8'h81;
        mem[11] = 8'h81;
        mem[12] = 8'h82;
        mem[13] = 8'h82;
        mem[14] = 8'h82;
        mem[15] = 8'h84;
        mem[16] = 8'h84;
        mem[17] = 8'h86;
        mem[18] = 8'h88;
        mem[19] = 8'h8a;
        mem[20] = 8'h8c;
        mem[21] = 8'h8f;
        mem[22] = 8'h93;
        mem[23] = 8'h98;
        mem[24] = 8'h9e;
        mem[25] = 8'ha6;
        mem[26] = 8'hae;
        mem[27] = 8'hb9;
        mem[28] = 8'hc4;
        mem[29] = 8'hd2;
        mem[30] = 8'he0;
        mem[31] = 8'hf0;
        mem[32] = 8'h0;
        mem[33] = 8'h10;
        mem[34] = 8'h1f;
        mem[35] = 8'h2e;
        mem[36] = 8'h3b;
        mem[37] = 8'h46;
        mem[38] = 8'h51;
        mem[39] = 8'h5a;
        mem[40] = 8'h61;
        mem[41] = 8'h68;
        mem[42] = 8'h6c;
        mem[43] = 8'h70;
        mem[44] = 8'h74;
        mem[45] = 8'h76;
        mem[46] = 8'h78;
        mem[47] = 8'h7a;
        mem[48] = 8'h7b;
        mem[49] = 8'h7c;
        mem[50] = 8'h7d;
        mem[51] = 8'h7e;
        mem[52] = 8'h7e;
        mem[53] = 8'h7e;
        mem[54] = 8'h7e;
        mem[55] = 8'h7f;
        mem[56] = 8'h7f;
        mem[57] = 8'h7f;
        mem[58] = 8'h7f;
        mem[59] = 8'h7f;
        mem[60] = 8'h7f;
        mem[61] = 8'h7f;
        mem[62] = 8'h7f;
        mem[63] = 8'h7f;
    end
    always @(posedge clk) begin
        if (en) q <= mem[addr];
    end
endmodule
`default_nettype wire
