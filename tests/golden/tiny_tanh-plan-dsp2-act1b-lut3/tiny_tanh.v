// golden case tiny_tanh-plan-dsp2-act1b-lut3
// Model tiny_tanh (hash 33db28c2186c470f), target xc7z020clg400-1, scheduled for 200 MHz.
// LATENCY = 12 cycles, II = 3 cycle(s): a vector taken at cycle t (in_valid && in_ready)
// appears at t + LATENCY with out_valid high; a new vector can be taken every II cycles.
// in_data: 2 x Q6.3 (6 bits each, element 0 in the least significant bits).
// out_data: 1 x Q10.6 (10 bits each, element 0 in the least significant bits).
`timescale 1ns / 1ps
`default_nettype none
module tiny_tanh (
    input  wire                  clk,
    input  wire                  rst,
    input  wire                  in_valid,
    output wire                  in_ready,
    input  wire [11:0] in_data,
    output reg                   out_valid,
    output wire [9:0] out_data
);
    // ---- valid pipe: tap k is high k cycles after a vector was taken ----
    wire n_accept = in_valid & in_ready;
    reg [11:1] n_vp;
    always @(posedge clk) begin
        if (rst) n_vp <= 11'd0;
        else n_vp <= {n_vp[10:1], n_accept};
    end
    assign in_ready = ~rst & ~(|n_vp[2:1]);
    always @(posedge clk) begin
        if (rst) out_valid <= 1'b0;
        else out_valid <= n_vp[11];
    end

    // ---- datapath ----
    wire signed [5:0] n0_in0 = in_data[5:0];
    reg signed [5:0] n1_in0_q;
    always @(posedge clk) if (rst) n1_in0_q <= 6'd0; else if (n_accept) n1_in0_q <= n0_in0;
    wire signed [5:0] n2_in1 = in_data[11:6];
    reg signed [5:0] n3_in1_q;
    always @(posedge clk) if (rst) n3_in1_q <= 6'd0; else if (n_accept) n3_in1_q <= n2_in1;
    wire signed [5:0] n4_fc1_d0_xm = ({6{(n_vp[1] | n_vp[3])}} & n1_in0_q) | ({6{n_vp[2]}} & n3_in1_q);
    reg signed [5:0] n5_fc1_d0_xr;
    always @(posedge clk) if (rst) n5_fc1_d0_xr <= 6'd0; else n5_fc1_d0_xr <= n4_fc1_d0_xm;
    wire [1:0] n6_fc1_phase = {n_vp[3], n_vp[2]};
    wire signed [4:0] n7_fc1_d0_wr;
    tiny_tanh_rom0 u_n7_fc1_d0_wr (.clk(clk), .en(1'b1), .addr(n6_fc1_phase), .q(n7_fc1_d0_wr));
    wire signed [10:0] n8_fc1_d0_m = $signed({{5{n5_fc1_d0_xr[5]}}, n5_fc1_d0_xr}) * $signed({{6{n7_fc1_d0_wr[4]}}, n7_fc1_d0_wr});
    wire signed [0:0] n9_fc1_d0_b0 = $signed(1'h0);
    wire signed [5:0] n10_fc1_d0_b1 = $signed(6'h10);
    wire [0:0] n11_fc1_d0_one = 1'h1;
    wire [0:0] n12_fc1_d0_startm = ({1{(n_vp[1] | n_vp[3])}} & n11_fc1_d0_one);
    reg [0:0] n13_fc1_d0_start;
    always @(posedge clk) if (rst) n13_fc1_d0_start <= 1'd0; else n13_fc1_d0_start <= $signed(n12_fc1_d0_startm);
    wire signed [5:0] n14_fc1_d0_biasm = ({6{n_vp[1]}} & {{5{n9_fc1_d0_b0[0]}}, n9_fc1_d0_b0}) | ({6{n_vp[3]}} & n10_fc1_d0_b1);
    reg signed [5:0] n15_fc1_d0_bias;
    always @(posedge clk) if (rst) n15_fc1_d0_bias <= 6'd0; else n15_fc1_d0_bias <= n14_fc1_d0_biasm;
    wire signed [10:0] n16_fc1_d0_fb = n13_fc1_d0_start ? {{5{n15_fc1_d0_bias[5]}}, n15_fc1_d0_bias} : n18_fc1_d0_acc;
    wire signed [10:0] n17_fc1_d0_s = n8_fc1_d0_m + n16_fc1_d0_fb;
    reg signed [10:0] n18_fc1_d0_acc;
    always @(posedge clk) if (rst) n18_fc1_d0_acc <= 11'd0; else n18_fc1_d0_acc <= n17_fc1_d0_s;
    wire signed [10:0] n19_fc1_d0_r_q = n18_fc1_d0_acc;
    wire signed [10:0] n19_fc1_d0_r = n19_fc1_d0_r_q[10:0];
    reg signed [10:0] n20_fc1_u0_st;
    always @(posedge clk) if (n_vp[4]) n20_fc1_u0_st <= n19_fc1_d0_r;
    reg signed [10:0] n21_fc1_y0;
    always @(posedge clk) if (rst) n21_fc1_y0 <= 11'd0; else if (n_vp[5]) n21_fc1_y0 <= n20_fc1_u0_st;
    wire signed [5:0] n22_fc1_d1_xm = ({6{(n_vp[1] | n_vp[3])}} & n3_in1_q) | ({6{n_vp[2]}} & n1_in0_q);
    reg signed [5:0] n23_fc1_d1_xr;
    always @(posedge clk) if (rst) n23_fc1_d1_xr <= 6'd0; else n23_fc1_d1_xr <= n22_fc1_d1_xm;
    wire signed [5:0] n24_fc1_d1_wr;
    tiny_tanh_rom1 u_n24_fc1_d1_wr (.clk(clk), .en(1'b1), .addr(n6_fc1_phase), .q(n24_fc1_d1_wr));
    wire signed [10:0] n25_fc1_d1_m = $signed({{5{n23_fc1_d1_xr[5]}}, n23_fc1_d1_xr}) * $signed({{5{n24_fc1_d1_wr[5]}}, n24_fc1_d1_wr});
    wire signed [6:0] n26_fc1_d1_b2 = $signed(7'h40);
    wire [0:0] n27_fc1_d1_startm = ({1{(n_vp[1] | n_vp[2])}} & n11_fc1_d0_one);
    reg [0:0] n28_fc1_d1_start;
    always @(posedge clk) if (rst) n28_fc1_d1_start <= 1'd0; else n28_fc1_d1_start <= $signed(n27_fc1_d1_startm);
    wire signed [6:0] n29_fc1_d1_biasm = ({7{n_vp[1]}} & {{6{n9_fc1_d0_b0[0]}}, n9_fc1_d0_b0}) | ({7{n_vp[2]}} & n26_fc1_d1_b2);
    reg signed [6:0] n30_fc1_d1_bias;
    always @(posedge clk) if (rst) n30_fc1_d1_bias <= 7'd0; else n30_fc1_d1_bias <= n29_fc1_d1_biasm;
    wire signed [10:0] n31_fc1_d1_fb = n28_fc1_d1_start ? {{4{n30_fc1_d1_bias[6]}}, n30_fc1_d1_bias} : n33_fc1_d1_acc;
    wire signed [10:0] n32_fc1_d1_s = n25_fc1_d1_m + n31_fc1_d1_fb;
    reg signed [10:0] n33_fc1_d1_acc;
    always @(posedge clk) if (rst) n33_fc1_d1_acc <= 11'd0; else n33_fc1_d1_acc <= n32_fc1_d1_s;
    wire signed [10:0] n34_fc1_d1_r_q = n33_fc1_d1_acc;
    wire signed [10:0] n34_fc1_d1_r = n34_fc1_d1_r_q[10:0];
    reg signed [10:0] n35_fc1_u1_ps;
    always @(posedge clk) if (rst) n35_fc1_u1_ps <= 11'd0; else if (n_vp[3]) n35_fc1_u1_ps <= n33_fc1_d1_acc;
    reg signed [10:0] n36_fc1_y2;
    always @(posedge clk) if (rst) n36_fc1_y2 <= 11'd0; else if (n_vp[5]) n36_fc1_y2 <= n34_fc1_d1_r;
    wire [10:0] n37_fc1_u1_sum_h;
    tiny_tanh_add #(.W(11), .SUB(0)) u_n37_fc1_u1_sum (.a(n18_fc1_d0_acc), .b(n35_fc1_u1_ps), .s(n37_fc1_u1_sum_h));
    wire signed [10:0] n37_fc1_u1_sum = n37_fc1_u1_sum_h;
    wire signed [10:0] n38_fc1_u1_r_q = n37_fc1_u1_sum;
    wire signed [10:0] n38_fc1_u1_r = n38_fc1_u1_r_q[10:0];
    reg signed [10:0] n39_fc1_y1;
    always @(posedge clk) if (rst) n39_fc1_y1 <= 11'd0; else if (n_vp[5]) n39_fc1_y1 <= n38_fc1_u1_r;
    wire signed [10:0] n40_fc1_tanh_l0_xm = ({11{n_vp[6]}} & n21_fc1_y0) | ({11{n_vp[7]}} & n39_fc1_y1) | ({11{n_vp[8]}} & n36_fc1_y2);
    reg signed [10:0] n41_fc1_tanh_l0_xr;
    always @(posedge clk) if (rst) n41_fc1_tanh_l0_xr <= 11'd0; else if ((n_vp[6] | n_vp[7] | n_vp[8])) n41_fc1_tanh_l0_xr <= n40_fc1_tanh_l0_xm;
    wire signed [10:0] n42_fc1_tanh_ix_x = n41_fc1_tanh_l0_xr;
    wire signed [11:0] n42_fc1_tanh_ix_s = $signed({n42_fc1_tanh_ix_x[10], n42_fc1_tanh_ix_x}) + $signed({8'd0, {4{n42_fc1_tanh_ix_x[10]}}});
    wire signed [7:0] n42_fc1_tanh_ix_t = n42_fc1_tanh_ix_s[11:4];
    wire n42_fc1_tanh_ix_s_unused = &{1'b0, n42_fc1_tanh_ix_s[3:0]};
    wire signed [8:0] n42_fc1_tanh_ix_w = $signed({{1{n42_fc1_tanh_ix_t[7]}}, n42_fc1_tanh_ix_t});
    wire signed [8:0] n42_fc1_tanh_ix_i = (n42_fc1_tanh_ix_w < $signed(9'h1e0)) ? $signed(9'h0) : (n42_fc1_tanh_ix_w > $signed(9'h1f)) ? $signed(9'h3f) : n42_fc1_tanh_ix_w + $signed(9'h20);
    wire [5:0] n42_fc1_tanh_ix = n42_fc1_tanh_ix_i[5:0];
    wire n42_fc1_tanh_ix_i_unused = &{1'b0, n42_fc1_tanh_ix_i[8:6]};
    wire signed [7:0] n43_fc1_tanh_l0_rom;
    reg n43_fc1_tanh_l0_rom_en;
    always @(posedge clk) if (rst) n43_fc1_tanh_l0_rom_en <= 1'b0; else n43_fc1_tanh_l0_rom_en <= (n_vp[6] | n_vp[7] | n_vp[8]);
    tiny_tanh_rom2 u_n43_fc1_tanh_l0_rom (.clk(clk), .en(n43_fc1_tanh_l0_rom_en), .addr(n42_fc1_tanh_ix), .q(n43_fc1_tanh_l0_rom));
    reg signed [7:0] n44_fc1_tanh_e0_st;
    always @(posedge clk) if (n_vp[8]) n44_fc1_tanh_e0_st <= n43_fc1_tanh_l0_rom;
    reg signed [7:0] n45_fc1_tanh_y0;
    always @(posedge clk) if (rst) n45_fc1_tanh_y0 <= 8'd0; else if (n_vp[10]) n45_fc1_tanh_y0 <= n44_fc1_tanh_e0_st;
    reg signed [7:0] n46_fc1_tanh_e1_st;
    always @(posedge clk) if (n_vp[9]) n46_fc1_tanh_e1_st <= n43_fc1_tanh_l0_rom;
    reg signed [7:0] n47_fc1_tanh_y1;
    always @(posedge clk) if (rst) n47_fc1_tanh_y1 <= 8'd0; else if (n_vp[10]) n47_fc1_tanh_y1 <= n46_fc1_tanh_e1_st;
    reg signed [7:0] n48_fc1_tanh_y2;
    always @(posedge clk) if (rst) n48_fc1_tanh_y2 <= 8'd0; else if (n_vp[10]) n48_fc1_tanh_y2 <= n43_fc1_tanh_l0_rom;
    wire signed [10:0] n49_fc2_u0_bias = $signed(11'h200);
    wire signed [11:0] n50_fc2_u0_a0 = $signed({{1{n49_fc2_u0_bias[10]}}, n49_fc2_u0_bias}) - ($signed({{4{n47_fc1_tanh_y1[7]}}, n47_fc1_tanh_y1}) <<< 3);
    wire [9:0] n51_fc2_u0_a0_sa = {{2{n45_fc1_tanh_y0[7]}}, n45_fc1_tanh_y0};
    wire n51_fc2_u0_a0_sa_unused = &{1'b0, n51_fc2_u0_a0_sa[0:0]};
    wire [8:0] n51_fc2_u0_a0_h;
    tiny_tanh_add #(.W(9), .SUB(0)) u_n51_fc2_u0_a0 (.a(n51_fc2_u0_a0_sa[9:1]), .b({{1{n48_fc1_tanh_y2[7]}}, n48_fc1_tanh_y2}), .s(n51_fc2_u0_a0_h));
    wire signed [9:0] n51_fc2_u0_a0 = {n51_fc2_u0_a0_h, n45_fc1_tanh_y0[0:0]};
    wire [13:0] n52_fc2_u0_a1_sa = {{2{n50_fc2_u0_a0[11]}}, n50_fc2_u0_a0};
    wire n52_fc2_u0_a1_sa_unused = &{1'b0, n52_fc2_u0_a1_sa[3:0]};
    wire [9:0] n52_fc2_u0_a1_h;
    tiny_tanh_add #(.W(10), .SUB(0)) u_n52_fc2_u0_a1 (.a(n52_fc2_u0_a1_sa[13:4]), .b(n51_fc2_u0_a0), .s(n52_fc2_u0_a1_h));
    wire signed [13:0] n52_fc2_u0_a1 = {n52_fc2_u0_a1_h, n50_fc2_u0_a0[3:0]};
    wire signed [13:0] n53_fc2_u0_r_x = n52_fc2_u0_a1;
    wire signed [6:0] n53_fc2_u0_r_q = $signed(n53_fc2_u0_r_x[13:7]);
    wire n53_fc2_u0_r_x_unused = &{1'b0, n53_fc2_u0_r_x[6:0]};
    wire signed [9:0] n53_fc2_u0_r = $signed({{3{n53_fc2_u0_r_q[6]}}, n53_fc2_u0_r_q});
    reg signed [9:0] n54_fc2_y0;
    always @(posedge clk) if (n_vp[11]) n54_fc2_y0 <= n53_fc2_u0_r;

    assign out_data = n54_fc2_y0;
endmodule
`default_nettype wire
